"""The safety checks: a configuration (:mod:`.configuration`), a motion between two
(:mod:`.motion`), and the independent FCL check of a trajectory (:mod:`.fcl`)."""
