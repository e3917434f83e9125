# SG-DQN (Zhou et al. 2022): two GAT layers at the robot node and a dueling head of one Q-value per action.
name: sgdqn                       # model registry name
robot_mlp: [64, 32]               # robot embedding 9 -> 64 -> 32
human_mlp: [64, 32]               # human embedding 5 -> 64 -> 32
layer: gat                        # graph layer; gat scores pairs with 64 -> 64 -> 1, LeakyReLU 0.04
trunk_mlp: [128, 128]             # dueling trunk 32 -> 128 -> 128
value_mlp: [128]                  # value stream 128 -> 128 -> 1
advantage_mlp: [128]              # advantage stream 128 -> 128 -> n_actions
n_actions: null                   # Q-values; null: the env's discrete actions (81, SPEC §1.5)
