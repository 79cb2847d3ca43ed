%YAML:1.0
---
type: charuco
cols: 9
rows: 6
square_m: 0.03
marker_m: 5.022
dictionary: DICT_4X4_50
