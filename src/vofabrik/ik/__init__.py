"""Inverse kinematics: FABRIK, the VO-FABRIK passes (position and oriented), seeds, the single
solve and the batch."""
