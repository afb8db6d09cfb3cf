"""Joint-limited IK for the built-in Float Arm, from its wrapped home."""

from __future__ import annotations

import vofabrik


def main() -> None:
    arm = vofabrik.robots.float_arm()
    q0 = arm.home("wrapped")
    for target in ([1.8, 0.5, 0.4], [1.0, -1.0, 0.2]):
        result = vofabrik.solve_ik(arm, target, q0)
        print(
            target,
            result.status.value,
            f"{result.residual * 1e3:.3f} mm",
            f"{result.iterations} iterations",
        )


if __name__ == "__main__":
    main()
