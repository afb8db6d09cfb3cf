# A direction map: one planning run per tip target inside the built-in cavity, each target a
# direction goal looking along +x (the arm's own axis through the opening), from the extended
# home; each trajectory is checked independently with FCL. Run it (about 1.5 minutes on 2 cores):
#   vofabrik sweep examples/cavity_look_along.yaml -o out/cavity_look_along.csv
# The table's angle_error_rad column gives each run's final angle to the direction.
name: cavity-look-along
scene: cavity-extended
grid:
  x: {min: 2.2, max: 2.6, step: 0.2}
  y: 0.0
  z: [-0.2, 0.0, 0.2]
  direction: [1, 0, 0]
  angle_tolerance: 0.1
check: true
