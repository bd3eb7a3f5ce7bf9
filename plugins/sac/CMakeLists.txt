# Soft Actor-Critic agent.
bcpo_add_plugin(sac SOURCES src/sac.cpp src/plugin.cpp)
