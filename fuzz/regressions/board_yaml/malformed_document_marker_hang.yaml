%YAML:1.0
---ML:1.
-1--
type: charu%co
coYAML:1.0
---
ls: 9
rowe_mty