# The fast schedule of astg_spatial (issue #11): its SPEC schedule scaled by algorithm/fast_scaling.yaml.
defaults: [astg_spatial, fast_scaling] # algorithm/astg_spatial.yaml, then the fast scaling
