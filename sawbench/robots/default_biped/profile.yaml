# The sawbench default biped (works with nothing downloaded). See docs/default-biped.md.
schema_version: 1
name: default_biped
description: "Self-written Digit-scale biped (47.2 kg, 1.62 m) with a model-based DCM + whole-body controller."
model:
  mjcf: biped.xml
  floor_geom: floor
base_body: pelvis
feet:
  - {name: left, bodies: [left_foot]}
  - {name: right, bodies: [right_foot]}
rope: {site: rope}           # 1.22 m above the ground when standing
actuation:
  mode: torque               # joint torques in N·m (gear 1 motors, limits = ctrlrange)
standing_pose:
  # the model's "stand" keyframe: pelvis at 0.96 m, knees bent 35 deg, CoM over the sole centres
  qpos: [0,0,0.96,1,0,0,0,0,0,-0.291294,0.604931,-0.313637,0,0,0,-0.291294,0.604931,-0.313637,0]
fall:
  base_height_min_m: 0.55
  tilt_max_deg: 50
  non_foot_contact: true
# configurations of the same controller (docs/default-biped.md, "Controller variants")
controllers:
  default: "sawbench.robots.default_biped.controller:make_controller"              # 0.40 s steps
  default-quick: "sawbench.robots.default_biped.controller:make_quick_controller"  # 0.36 s steps
  # 0.36 s steps, no push-recovery step: the demo's second controller
  default-quick-ankle: "sawbench.robots.default_biped.controller:make_quick_ankle_controller"
default_controller: default
