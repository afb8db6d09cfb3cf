# The Float Arm, straight along +x, must bring its tip round a sphere that stands on the
# straight path to the goal. Plan and check it:
#   vofabrik plan examples/sphere_on_path.yaml -o traj.json
#   vofabrik check examples/sphere_on_path.yaml traj.json
robot: float_arm
start: extended
obstacles:
  - {center: [2.65, 0.3, 0.0], radius: 0.08}
goals: [[2.4, 0.6, 0.0]]
time_step: 0.2
max_speed: 0.1
tolerance: 0.005
margin: 0.01
max_steps: 200
