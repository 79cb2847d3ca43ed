%YAML:1.0
---Jmï%YAML:1.0
---
mode: eye_to_handde: eye_to_hand
T_a:ws:  M
T_base_cameratrix
   rows: 4
   cols: 2
   dt: d
   tata:. ]
