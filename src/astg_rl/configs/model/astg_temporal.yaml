# ASTG-temporal ablation: the temporal branch only.
defaults: [astg, _self_]          # everything else as in model/astg.yaml
name: astg_temporal               # model registry name
branches: [temporal]              # no spatial branch
