name: run
env: &e {backend: mujoco, task: cartpole}
eval_env: *e
encoder: {_replace_: true, name: infonce, hidden: [64]}
agent: {<<: *e, lr: 3e-4}
