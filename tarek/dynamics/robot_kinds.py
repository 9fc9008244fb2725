"""example-robot-data's robots by kind, arms first (``tarek list --robots``).

The kinds come from a small table maintained here (:data:`KINDS`), not from the models'
structure: what a robot is cannot be read from its URDF reliably (example-robot-data gives so100,
an arm, a floating base; a flying arm is one serial chain, as an arm is; baxter is two arms on a
torso). The table's rule: an *arm* is a fixed-base manipulator (one arm, or two on a fixed
torso, with or without its gripper); a *hand* is a multi-fingered hand on its own; *legged robots*
walk on legs and have no arms; *humanoids* have a human's body plan (whole, upper or lower body);
*mobile manipulators* carry arms on a moving base (wheels, legs, a drone, an underwater vehicle);
*others* is the rest (drones without arms) and every name the table does not know (a newer
example-robot-data's). tests/test_robot_kinds.py checks the table against the models' structure.
"""

from __future__ import annotations

__all__ = ["KIND_ORDER", "KINDS", "robots_by_kind"]

#: the kinds, in the order ``tarek list --robots`` prints them
KIND_ORDER = ("arms", "hands", "legged robots", "humanoids", "mobile manipulators", "others")

#: the kind of each example-robot-data robot (3.x) that is not "others"
KINDS: dict[str, str] = {
    **dict.fromkeys(
        [
            "asr_twodof",
            "baxter",
            "bravo7_gripper",
            "bravo7_no_ee",
            "double_pendulum",
            "double_pendulum_continuous",
            "double_pendulum_simple",
            "finger_edu",
            "kinova",
            "panda",
            "panda_collision",
            "so100",
            "so101",
            "talos_arm",
            "ur10",
            "ur10_limited",
            "ur3",
            "ur3_gripper",
            "ur3_limited",
            "ur5",
            "ur5_gripper",
            "ur5_limited",
            "xarm7",
            "z1",
        ],
        "arms",
    ),
    **dict.fromkeys(["allegro_left_hand", "allegro_right_hand"], "hands"),
    **dict.fromkeys(
        [
            "a1",
            "anymal",
            "anymal_c",
            "b1",
            "bolt",
            "cassie",
            "go1",
            "go2",
            "hyq",
            "laikago",
            "quadruped",
            "solo8",
            "solo12",
        ],
        "legged robots",
    ),
    **dict.fromkeys(
        [
            "alex_nub_hands",
            "alex_psyonic_hands",
            "alex_sake_hands",
            "alexander",
            "g1",
            "g1_with_hands",
            "human",
            "icub",
            "icub_reduced",
            "romeo",
            "simple_humanoid",
            "simple_humanoid_classical",
            "talos",
            "talos_box",
            "talos_full",
            "talos_full_box",
            "talos_legs",
        ],
        "humanoids",
    ),
    **dict.fromkeys(
        [
            "anymal_kinova",
            "b1_z1",
            "bluevolta_bravo7_gripper",
            "bluevolta_bravo7_no_ee",
            "borinot",
            "centauro",
            "falcon_bravo7_gripper",
            "falcon_bravo7_no_ee",
            "hextilt",
            "pr2",
            "tiago",
            "tiago_dual",
            "tiago_no_hand",
            "tiago_pro",
        ],
        "mobile manipulators",
    ),
}


def robots_by_kind(names: list[str]) -> dict[str, list[str]]:
    """``names`` (example-robot-data's) grouped by kind, in :data:`KIND_ORDER`, sorted in each kind;
    a name :data:`KINDS` does not know is one of the others."""
    groups: dict[str, list[str]] = {kind: [] for kind in KIND_ORDER}
    for name in sorted(names):
        groups[KINDS.get(name, "others")].append(name)
    return groups
