%YAML:1.0
---
# Cartesian arm axes (pomona calibrate arm): steps = steps_per_m * position_m + offset_steps, base frame, metres; workspace [min_m, max_m]; residuals of the least-squares fit in steps
x:
   steps_per_m: 7.9971972228641607e+04
   offset_steps: -2.3905660463950517e+03
   min_m: -1.0000000000000000e-04
   max_m: 8.0029999999999990e-01
   n_samples: 9
   rms_residual_steps: 1.6053000442058167e+01
   max_residual_steps: 2.5768746607001958e+01
y:
   steps_per_m: 8.0062110083368578e+04
   offset_steps: 1.6053374740055585e+03
   min_m: -2.9990000000000000e-01
   max_m: 2.9949999999999999e-01
   n_samples: 9
   rms_residual_steps: 2.4877014058101679e+01
   max_residual_steps: 3.9351837288768365e+01
z:
   steps_per_m: 3.9992862987124239e+05
   offset_steps: -3.9958120994167926e+04
   min_m: 9.9699999999999997e-02
   max_m: 6.9979999999999998e-01
   n_samples: 9
   rms_residual_steps: 7.2388106143658518e+01
   max_residual_steps: 9.3316680303280009e+01
