%YAML:1.0
---
sensor: "zed2"
radius:
   max_m: 0.06
detector:
   classes: [ 47 ]
threads: 2
