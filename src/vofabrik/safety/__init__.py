"""The safety checks: a configuration (:mod:`.configuration`), a motion between two
(:mod:`.motion`), and the independent FCL check of a trajectory (:mod:`.fcl`; its report, models
and sampler in :mod:`.fcl_report`, :mod:`.fcl_models` and :mod:`.fcl_sampler`)."""
