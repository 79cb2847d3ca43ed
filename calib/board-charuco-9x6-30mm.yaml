%YAML:1.0
---
# ChArUco board: 10 x 7 squares of 30 mm (9 x 6 inner corners), 22 mm DICT_4X4_50 markers.
type: charuco
cols: 9
rows: 6
square_m: 0.03
marker_m: 0.022
dictionary: DICT_4X4_50
