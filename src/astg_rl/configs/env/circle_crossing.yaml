# n dynamic circle-crossing humans, no static ones (paper Table I, left)
defaults: [default, _self_] # start from env/default.yaml
scenario: circle_crossing  # scenario registry name
n_dynamic: 5               # dynamic circle-crossing humans
n_static: null             # static humans (null: the scenario's own count)
