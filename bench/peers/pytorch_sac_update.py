#!/usr/bin/env python3
"""The PyTorch side of bench/pytorch_peer.sh: SAC updates per second on one CPU thread.

The same update `bcpo bench sac` times: twin critics and their Polyak targets, a tanh-Gaussian
actor, a learned entropy weight, Adam everywhere; [256, 256] ReLU networks, minibatches drawn
uniformly from a buffer of random transitions. Prints one JSON line. Exits 3 (with a message)
when PyTorch cannot be imported, so the caller can skip.
"""
import argparse
import json
import math
import sys
import time

try:
    import torch
    from torch import nn
except ImportError as error:  # not in Debian 12: nothing to measure here
    print(f"pytorch_sac_update: PyTorch is not importable ({error})", file=sys.stderr)
    sys.exit(3)


def mlp(inputs, outputs, hidden):
    layers, width = [], inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, outputs))
    return nn.Sequential(*layers)


class Sac:
    def __init__(self, obs, act, hidden, lr=3e-4, gamma=0.99, tau=0.005):
        self.actor = mlp(obs, 2 * act, hidden)
        self.q1, self.q2 = mlp(obs + act, 1, hidden), mlp(obs + act, 1, hidden)
        self.q1_target, self.q2_target = mlp(obs + act, 1, hidden), mlp(obs + act, 1, hidden)
        self.q1_target.load_state_dict(self.q1.state_dict())
        self.q2_target.load_state_dict(self.q2.state_dict())
        for p in list(self.q1_target.parameters()) + list(self.q2_target.parameters()):
            p.requires_grad_(False)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.critic_opt = torch.optim.Adam(
            list(self.q1.parameters()) + list(self.q2.parameters()), lr=lr)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=lr)
        self.gamma, self.tau, self.target_entropy = gamma, tau, -float(act)

    def policy(self, obs):
        mean, log_std = self.actor(obs).chunk(2, dim=-1)
        log_std = -5 + 3.5 * (torch.tanh(log_std) + 1)  # soft bounds [-5, 2]
        std = log_std.exp()
        noise = torch.randn_like(mean)
        pre = mean + std * noise
        action = torch.tanh(pre)
        log_prob = (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob -= (2 * (math.log(2) - pre - nn.functional.softplus(-2 * pre))).sum(-1)
        return action, log_prob

    def update(self, s, a, r, s2, done):
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2 = self.policy(s2)
            x2 = torch.cat([s2, a2], -1)
            q_next = torch.min(self.q1_target(x2), self.q2_target(x2)).squeeze(-1)
            y = r + self.gamma * (1 - done) * (q_next - alpha * logp2)
        x = torch.cat([s, a], -1)
        critic_loss = ((self.q1(x).squeeze(-1) - y) ** 2).mean() + \
            ((self.q2(x).squeeze(-1) - y) ** 2).mean()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        pi, logp = self.policy(s)
        xp = torch.cat([s, pi], -1)
        actor_loss = (alpha * logp - torch.min(self.q1(xp), self.q2(xp)).squeeze(-1)).mean()
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_opt.step()

        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        self.alpha_opt.zero_grad(set_to_none=True)
        alpha_loss.backward()
        self.alpha_opt.step()
        with torch.no_grad():
            for net, target in ((self.q1, self.q1_target), (self.q2, self.q2_target)):
                for p, t in zip(net.parameters(), target.parameters()):
                    t.mul_(1 - self.tau).add_(p, alpha=self.tau)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--obs-dim", type=int, default=17)
    parser.add_argument("--act-dim", type=int, default=6)
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--hidden", type=int, default=256)
    parser.add_argument("--updates", type=int, default=1000)
    parser.add_argument("--buffer", type=int, default=100000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    agent = Sac(args.obs_dim, args.act_dim, [args.hidden, args.hidden])
    n = args.buffer
    states, next_states = torch.randn(n, args.obs_dim), torch.randn(n, args.obs_dim)
    actions, rewards = torch.rand(n, args.act_dim) * 2 - 1, torch.randn(n)
    dones = (torch.rand(n) < 0.01).float()

    def one_update():
        i = torch.randint(0, n, (args.batch,))
        agent.update(states[i], actions[i], rewards[i], next_states[i], dones[i])

    for _ in range(20):  # warm-up: allocator and kernels
        one_update()
    start = time.perf_counter()
    for _ in range(args.updates):
        one_update()
    seconds = time.perf_counter() - start
    config = torch.__config__.show()
    blas = next((line.strip() for line in config.splitlines() if "BLAS_INFO" in line), "unknown")
    print(json.dumps({"updates_per_second": args.updates / seconds, "torch": torch.__version__,
                      "threads": torch.get_num_threads(), "blas": blas, "batch": args.batch,
                      "hidden": args.hidden, "updates_measured": args.updates}))


if __name__ == "__main__":
    main()
