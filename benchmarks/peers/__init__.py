"""Peer IK solvers run side by side with vofabrik (see ``benchmarks/peers_bench.py``).

Each module holds one adapter with the same small interface (:class:`common.Peer`): ``setup``
with the robot's URDF text and the scene's obstacle spheres, then ``step(q_prev, target)``
returning the next configuration. The adapters import their library lazily, so this package
imports without any peer installed.
"""
