# RGL, value-based (Chen et al. 2020): learned relation graph, two GCN layers, robot-node value.
name: rgl                         # model registry name
robot_mlp: [64, 32]               # robot embedding 6 -> 64 -> 32
human_mlp: [64, 32]               # human embedding 7 -> 64 -> 32
layers: 2                         # graph convolutions H' = ReLU(A H W) + H, one shared A
value_mlp: [150, 100, 100]        # value head on the robot node: 32 -> 150 -> 100 -> 100 -> 1
