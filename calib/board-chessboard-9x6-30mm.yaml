%YAML:1.0
---
# Chessboard used by `pomona synth calib` and the hand-eye tests: 9 x 6 inner corners, 30 mm squares.
type: chessboard
cols: 9
rows: 6
square_m: 0.03
