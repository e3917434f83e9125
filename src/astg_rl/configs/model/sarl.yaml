# SARL (Chen et al. 2019): pairwise MLPs, self-attention pooling, value MLP; SPEC §3 sizes.
name: sarl                        # model registry name
mlp1: [150, 100]                  # joint state 13 -> 150 -> 100
mlp2: [100, 50]                   # 100 -> 100 -> 50, pooled by the attention
attention_mlp: [100, 100]         # scores on [mlp1_i, mean mlp1]: 200 -> 100 -> 100 -> 1
value_mlp: [150, 100, 100]        # mlp3 on [self 6, crowd 50]: 56 -> 150 -> 100 -> 100 -> 1
