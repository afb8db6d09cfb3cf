"""Plan a scene file with VO-FABRIK, write the trajectory, check it independently with FCL."""

from __future__ import annotations

from pathlib import Path

import vofabrik


def main() -> None:
    here = Path(__file__).parent
    scene = vofabrik.load_scene(here / "sphere_on_path.yaml")
    trajectory = vofabrik.plan(scene)
    for goal in trajectory.goals:
        print(goal.position, goal.status.value, f"{goal.steps} steps")
    trajectory.to_json("sphere_on_path.json")
    print(vofabrik.check(scene, trajectory).summary())


if __name__ == "__main__":
    main()
