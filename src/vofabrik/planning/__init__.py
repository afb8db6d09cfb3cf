"""The motion planner: the plan entry (:mod:`.planner`), the run and its step (:mod:`.run`,
:mod:`.queries`, the compiled :mod:`.fast_step`), the solver choice (:mod:`.stepper`), oriented
goals, sensing, the tip VO, the near cache, the interrupt and the fallbacks (RRT, bridge)."""
