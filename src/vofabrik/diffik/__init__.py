"""Differential IK: the planner's step that moves every joint at once (compiled)."""
