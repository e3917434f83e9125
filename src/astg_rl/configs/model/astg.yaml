# ASTG (paper §IV): spatial graph + temporal graph + social attention + value head, SPEC §3 sizes.
name: astg                        # model registry name
branches: [spatial, temporal]     # branches feeding the social attention (ablations drop one)
spatial_mlp: [128, 64]            # MLP_S on s^r ⊕ s^i: 12 -> 128 -> 64
spatial_layer: gat                # spatial graph layer: gat, gatv2, gcn, identity
temporal_mlp: [64, 32]            # MLP_T per frame: 7 -> 64 -> 32
gru_hidden: 32                    # GRU state over the window
temporal_layer: gat               # temporal graph layer: gat, gatv2, gcn, identity
attention_mlp: [100, 100]         # f_α hidden sizes: 192 -> 100 -> 100 -> 1
value_mlp: [150, 100, 100]        # MLP_V hidden sizes: 101 -> 150 -> 100 -> 100 -> 1
layer_kwargs: {}                  # extra arguments for both graph layers (e.g. negative_slope)
