%YAML:1.0
-----re_m: 0.03
mar-pe: charuco
cols: 0
rows: 6
square_m: 0.03
marker_m: 0.022
33: D