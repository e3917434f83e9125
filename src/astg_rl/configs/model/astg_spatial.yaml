# ASTG-spatial ablation: the spatial branch only.
defaults: [astg, _self_]          # everything else as in model/astg.yaml
name: astg_spatial                # model registry name
branches: [spatial]               # no temporal branch
