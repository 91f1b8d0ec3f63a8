test: rotation
omega_rad_s: 30
