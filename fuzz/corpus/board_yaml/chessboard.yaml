%YAML:1.0
---
type: chessboard
cols: 9
rows: 6
square_m: 0.03
