# The evaluation suites of astg-eval (SPEC §1.3, paper Tables I and II): each a list of columns, the same test worlds for every method.
# label: the column's name in the tables; scenario: the scenario registry's name; n_dynamic / n_static: its humans
# (n_static null: the scenario's own count); group: dynamic / static (Table I) or complex (Table II).
paper:
  - {label: "5", scenario: circle_crossing, n_dynamic: 5, n_static: null, group: dynamic}    # 5 dynamic humans
  - {label: "10", scenario: circle_crossing, n_dynamic: 10, n_static: null, group: dynamic}  # 10 dynamic humans
  - {label: "15", scenario: circle_crossing, n_dynamic: 15, n_static: null, group: dynamic}  # 15 dynamic humans
  - {label: "5+2", scenario: distributed, n_dynamic: 5, n_static: 2, group: static}          # 5 dynamic + 2 static in a 3 m disk
  - {label: "5+4", scenario: distributed, n_dynamic: 5, n_static: 4, group: static}          # 5 dynamic + 4 static
  - {label: "5+8", scenario: distributed, n_dynamic: 5, n_static: 8, group: static}          # 5 dynamic + 8 static
  - {label: "DS", scenario: distributed, n_dynamic: 5, n_static: 5, group: complex}          # distributed: 5 + 5 static
  - {label: "RO", scenario: row3and2, n_dynamic: 5, n_static: null, group: complex}          # rows of 3 and 2 static humans
  - {label: "CO", scenario: concave5, n_dynamic: 5, n_static: null, group: complex}          # 5 static humans in a cup
# Real crowds (issue #41): the five ETH/UCY scenes, their people replayed (env.human.policy=replay), the robot
# invisible to them; each column's test worlds are its recording's start moments, up to --episodes.
real:
  - {label: "ETH", scenario: eth, n_dynamic: null, n_static: null, group: real, env: {human: {policy: replay}, robot: {visible: false}}}      # biwi_eth, up to 27 people
  - {label: "HOTEL", scenario: hotel, n_dynamic: null, n_static: null, group: real, env: {human: {policy: replay}, robot: {visible: false}}}  # biwi_hotel, up to 18
  - {label: "UNIV", scenario: univ, n_dynamic: null, n_static: null, group: real, env: {human: {policy: replay}, robot: {visible: false}}}    # students001 + 003, up to 75
  - {label: "ZARA1", scenario: zara1, n_dynamic: null, n_static: null, group: real, env: {human: {policy: replay}, robot: {visible: false}}}  # crowds_zara01, up to 20
  - {label: "ZARA2", scenario: zara2, n_dynamic: null, n_static: null, group: real, env: {human: {policy: replay}, robot: {visible: false}}}  # crowds_zara02, up to 20
# Dense crowds (issue #42): beyond the paper's 15, the 4 m circle's 20 crossers.
dense:
  - {label: "20", scenario: circle_crossing, n_dynamic: 20, n_static: null, group: dynamic}  # 20 dynamic humans
