# a training world of every density (issue #42): each world draws 5-20 circle crossers and 0-8 static humans
defaults: [default, _self_] # start from env/default.yaml
scenario: density_mix      # scenario registry name: crowd sizes drawn per world, the rest of the slots masked
n_dynamic: null            # drawn from density.dynamic instead
n_static: null             # drawn from density.static instead
density:
  dynamic: [5, 20]         # dynamic humans per world, lowest and highest, inclusive
  static: [0, 8]           # static humans per world, lowest and highest, inclusive
