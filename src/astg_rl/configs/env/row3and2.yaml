# 5 dynamic + a row of 3 and a row of 2 static humans (RO)
defaults: [default, _self_] # start from env/default.yaml
scenario: row3and2         # scenario registry name
n_dynamic: 5               # dynamic circle-crossing humans
n_static: null             # static humans (null: the scenario's own count)
