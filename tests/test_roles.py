"""robots.roles: limb chains, sides, elbows/knees and axes derived from the model, on the paper's pair (where
they must reproduce the hand-typed tables) and on every humanoid the Menagerie package ships (where what the
derivation gets wrong is listed and checked to still be so, not hidden)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import robots
from engine.objectives import NAIVE_ROLES
from robots.roles import RoleError, Roles, derive_roles, naive_roles
from tests.menagerie import ROBOT_FOLDERS, menagerie_dir, needs_menagerie
from tests.paper_tables import SEGMENT_JOINTS


def _roles(name: str) -> Roles:
    spec = robots.load(name)
    return derive_roles(spec.model(), spec.home_qpos)


def test_derivation_reproduces_the_hand_typed_naive_copy() -> None:
    assert naive_roles(_roles("hoap2"), _roles("khr2hv")) == NAIVE_ROLES


@pytest.mark.parametrize("name", robots.ROBOT_NAMES)
def test_retarget_segments_lie_on_the_derived_limbs(name: str) -> None:
    """Each hand-typed segment's joints are in the derived chain of the limb the segment is named after."""
    roles = _roles(name)
    for seg_name, (start, end, _) in SEGMENT_JOINTS[name].items():
        side = seg_name.split("_")[0]
        limb = f"{side}_arm" if seg_name.split("_")[1] in ("upper", "forearm") else f"{side}_leg"
        for joint in (start, end):
            assert joint in roles.chains[limb], (seg_name, joint, roles.chains[limb])


@pytest.mark.parametrize("name", robots.ROBOT_NAMES)
def test_every_hinge_has_one_role_and_roles_are_unique(name: str) -> None:
    roles = _roles(name)
    assert tuple(r.joint for r in roles.joints) == robots.load(name).joint_names
    keys = [r.key for r in roles.joints]
    assert len(set(keys)) == len(keys)
    for r in roles.joints:
        assert np.isclose(np.linalg.norm(r.axis_torso), 1.0)


# Each model's elbow and knee of each limb ("left_arm" -> joint), as its kinematics shows them (the hinge that
# bends the limb, not a twist along it). KNOWN_WRONG lists, per robot and limb, what the derivation picks
# instead where it is wrong; a robot's roles.toml fixes it (test_roles_file_fixes_a_wrong_elbow).
BENDS: dict[str, dict[str, str]] = {
    "robotis_op3": {"left_arm": "l_el", "right_arm": "r_el", "left_leg": "l_knee", "right_leg": "r_knee"},
    "unitree_g1": {"left_arm": "left_elbow_joint", "right_arm": "right_elbow_joint",
                   "left_leg": "left_knee_joint", "right_leg": "right_knee_joint"},
    "unitree_h1": {"left_arm": "left_elbow", "right_arm": "right_elbow",
                   "left_leg": "left_knee", "right_leg": "right_knee"},
    # T1's names follow its zero pose (arms out sideways): "Elbow_Pitch" turns about the upper arm (a twist,
    # range +-2.27 rad, 6 cm below the shoulder) and "Elbow_Yaw" bends the arm (one-sided range -2.44..0,
    # axis across the upper arm, 20 cm below the shoulder): the elbow is Elbow_Yaw.
    "booster_t1": {"left_arm": "Left_Elbow_Yaw", "right_arm": "Right_Elbow_Yaw",
                   "left_leg": "Left_Knee_Pitch", "right_leg": "Right_Knee_Pitch"},
    "apptronik_apollo": {"left_arm": "l_elbow_fe", "right_arm": "r_elbow_fe",
                         "left_leg": "l_knee_fe", "right_leg": "r_knee_fe"},
}
KNOWN_WRONG: dict[str, dict[str, str]] = {
    # none since the elbow/knee skips twists (a hinge within 45 degrees of the limb's line): H1's shoulder yaw
    # half-way down its upper arm and Apollo's wrist roll half-way along its arm and hand were taken before
}
HOME_KEYS = {"unitree_g1": "stand", "unitree_h1": "home", "booster_t1": "home", "apptronik_apollo": "stand",
             "berkeley_humanoid": "home"}


def _menagerie_roles(folder: str) -> Roles:
    model = mujoco.MjModel.from_xml_path(str(menagerie_dir() / folder / "scene.xml"))
    key = HOME_KEYS.get(folder)
    return derive_roles(model, np.array(model.key(key).qpos) if key else None)


@needs_menagerie
@pytest.mark.parametrize("folder", [f for f in ROBOT_FOLDERS if f != "berkeley_humanoid"])
def test_menagerie_limbs_sides_and_bends(folder: str) -> None:
    roles = _menagerie_roles(folder)
    for limb in ("left_arm", "right_arm", "left_leg", "right_leg"):
        chain = roles.chains[limb]
        assert chain, limb
        # sides: every joint of a left chain is named left (l_, left_, Left_), and so for right
        side = limb.split("_")[0]
        assert all(j.lower().startswith((side, side[0] + "_")) for j in chain), (limb, chain)
        bends = [r.joint for r in roles.joints if r.limb == limb and r.axis in ("elbow", "knee")]
        want = KNOWN_WRONG.get(folder, {}).get(limb, BENDS[folder][limb])
        assert bends == [want], (limb, bends, "expected", BENDS[folder][limb])


@needs_menagerie
def test_berkeley_humanoid_has_no_arms_and_is_refused() -> None:
    with pytest.raises(RoleError, match="2 hinged limb ends"):
        _menagerie_roles("berkeley_humanoid")


@needs_menagerie
def test_op3_naive_copy_from_khr2hv_pairs_the_same_roles() -> None:
    pairs = naive_roles(_roles("khr2hv"), _menagerie_roles("robotis_op3"))
    assert pairs == {
        "head_pan": "Head",
        "l_sho_pitch": "Left_Shoulder", "l_sho_roll": "Left_Arm1", "l_el": "Left_Hand",
        "r_sho_pitch": "Right_Shoulder", "r_sho_roll": "Right_Arm1", "r_el": "Right_Hand",
        "l_hip_roll": "Left_Hip", "l_hip_pitch": "Left_Leg1", "l_knee": "Left_Leg3",
        "l_ank_pitch": "Left_Ankle", "l_ank_roll": "Left_Foot",
        "r_hip_roll": "Right_Hip", "r_hip_pitch": "Right_Leg1", "r_knee": "Right_leg3",
        "r_ank_pitch": "Right_Ankle", "r_ank_roll": "Right_Foot",
    }
