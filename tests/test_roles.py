"""robots.roles: limb chains, sides, elbows/knees and axes derived from the model, on the paper's pair (where
they must reproduce the hand-typed tables) and on every humanoid the Menagerie package ships (where what the
derivation gets wrong is listed and checked to still be so, not hidden)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

import robots
from cli import main
from robots.roles import RoleError, Roles, derive_roles, naive_map, naive_roles, robot_roles
from robots.roles_file import ROLES_FILE, RolesFileError
from robots.segments import Point, derive_segments, robot_segments
from tests.menagerie import ROBOT_FOLDERS, menagerie_dir, needs_menagerie
from tests.paper_tables import NAIVE_ROLES, SEGMENT_JOINTS


def _roles(name: str) -> Roles:
    spec = robots.load(name)
    return derive_roles(spec.model(), spec.home_qpos)


def test_derivation_reproduces_the_hand_typed_naive_copy() -> None:
    assert naive_roles(_roles("hoap2"), _roles("khr2hv")) == NAIVE_ROLES
    assert naive_map("hoap2", "khr2hv") == NAIVE_ROLES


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


# Each armed Menagerie robot's left segments at home: (start body, end body, length in cm, rounded). Upper arm
# and thigh start at the shoulder/hip hinge nearest where the hinges' axes cross; forearms end at the wrist
# (G1's wrist roll, Apollo's wrist yaw past its forearm twist) or, with no wrist, where the hand reaches
# farthest (OP3 and T1 straight along the upper arm, H1's bent forward at home).
SEGMENTS_AT_HOME: dict[str, dict[str, tuple[str, str, int]]] = {
    "robotis_op3": {
        "left_upper_arm": ("l_sho_roll_link", "l_el_link", 9),
        "left_forearm": ("l_el_link", "l_el_link", 15),
        "left_thigh": ("l_hip_pitch_link", "l_knee_link", 11),
        "left_shank": ("l_knee_link", "l_ank_pitch_link", 11)},
    "unitree_g1": {
        "left_upper_arm": ("left_shoulder_roll_link", "left_elbow_link", 18),
        "left_forearm": ("left_elbow_link", "left_wrist_roll_link", 10),
        "left_thigh": ("left_hip_roll_link", "left_knee_link", 31),
        "left_shank": ("left_knee_link", "left_ankle_pitch_link", 30)},
    "unitree_h1": {
        "left_upper_arm": ("left_shoulder_roll_link", "left_elbow_link", 33),
        "left_forearm": ("left_elbow_link", "left_elbow_link", 32),
        "left_thigh": ("left_hip_roll_link", "left_knee_link", 42),
        "left_shank": ("left_knee_link", "left_ankle_link", 40)},
    "booster_t1": {
        "left_upper_arm": ("AL2", "left_hand_link", 21),
        "left_forearm": ("left_hand_link", "left_hand_link", 24),
        "left_thigh": ("Hip_Pitch_Left", "Shank_Left", 24),
        "left_shank": ("Shank_Left", "Ankle_Cross_Left", 28)},
    "apptronik_apollo": {
        "left_upper_arm": ("l_shoulder_aa_link", "l_elbow_fe_link", 32),
        "left_forearm": ("l_elbow_fe_link", "l_wrist_yaw_link", 26),
        "left_thigh": ("l_hip_fe_link", "l_knee_fe_link", 43),
        "left_shank": ("l_knee_fe_link", "l_ankle_ie_link", 43)},
}


@needs_menagerie
@pytest.mark.parametrize("folder", list(SEGMENTS_AT_HOME))
def test_menagerie_retarget_segments(folder: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(menagerie_dir() / folder / "scene.xml"))
    key = HOME_KEYS.get(folder)
    qpos = np.array(model.key(key).qpos) if key else None
    segs = derive_segments(model, qpos, derive_roles(model, qpos))
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)

    def world(p: Point) -> np.ndarray:
        b = model.body(p.body).id
        return np.asarray(data.xpos[b] + data.xmat[b].reshape(3, 3) @ np.asarray(p.local_m))

    got = {s: (segs[s].start.body, segs[s].end.body,
               round(100 * float(np.linalg.norm(world(segs[s].end) - world(segs[s].start)))))
           for s in SEGMENTS_AT_HOME[folder]}
    assert got == SEGMENTS_AT_HOME[folder]
    up = world(segs["left_foot_up"].end) - world(segs["left_foot_up"].start)
    assert up[2] / np.linalg.norm(up) > np.cos(np.radians(20))  # the sole's normal points up at home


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


# ------------------------------------------------------------------------------------------- roles.toml
@pytest.fixture
def robot_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A scratch IMITATE_ROBOT_PATH and data dir; robots loaded from them are forgotten afterwards."""
    monkeypatch.setenv("IMITATE_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(tmp_path / "extra"))
    robots.load.cache_clear()
    yield tmp_path / "extra"
    robots.load.cache_clear()


def _khr_copy(robot_path: Path, name: str, roles_toml: str | None) -> Path:
    folder = robot_path / name
    shutil.copytree(robots.scene_path("khr2hv").parent, folder)
    if roles_toml is not None:
        (folder / ROLES_FILE).write_text(roles_toml)
    return folder


WRONG_ELBOW = """# the left elbow moved up to the shoulder roll, the head counted as torso
[bends]
left_arm = "Left_Arm1"

[joints]
Head = { limb = "torso" }
"""


def test_roles_file_is_applied_to_roles_naive_copy_and_segments(robot_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    folder = _khr_copy(robot_path, "mykhr", WRONG_ELBOW)
    roles = robot_roles("mykhr")
    assert roles.role("Left_Arm1").key == ("left_arm", "elbow", 0)
    assert roles.role("Left_Hand").key == ("left_arm", "roll", 0)  # the replaced bend: its home axis, x
    assert roles.role("Head").key == ("torso", "yaw", 0) and roles.chains["head"] == ()
    assert robot_roles("khr2hv").role("Left_Hand").axis == "elbow"  # the built-in is untouched
    pairs = naive_map("khr2hv", "mykhr")
    assert pairs["Left_Arm1"] == "Left_Hand" and pairs["Left_Hand"] == "Left_Arm1" and "Head" not in pairs
    seg = robot_segments("mykhr")["left_upper_arm"]
    assert (seg.start.body, seg.end.body) == ("Left_Shoulder", "Left_Arm1")
    assert main(["robots", "check", str(folder), "--json"]) == 0
    found = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["roles file"]
    assert found["status"] == "ok"
    assert "left_arm elbow: Left_Hand -> Left_Arm1" in found["message"]
    assert "Head: head yaw -> torso yaw" in found["message"]


def test_robots_add_copies_the_roles_file(robot_path: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "src"
    src.mkdir()
    folder = _khr_copy(src, "khr_src", WRONG_ELBOW)
    assert main(["robots", "add", str(folder), "--name", "added"]) == 0
    capsys.readouterr()
    assert robot_roles("added").role("Left_Arm1").axis == "elbow"


@pytest.mark.parametrize(("text", "line", "message"), [
    ('[bends]\nleft_arm = "Left_Arm1"\nleft_wing = "Left_Hand"\n', 3, "unknown limb 'left_wing'"),
    ('[bends]\n\nright_leg = "Left_Leg3"\n', 3, "'Left_Leg3' is not a hinge of the right_leg"),
    ('[joints]\nLeft_Elbow = { limb = "left_arm" }\n', 2, "no hinge 'Left_Elbow'"),
    ('[joints]\nHead = { limb = "tail" }\n', 2, "unknown limb 'tail'"),
    ('[joints]\nHead = { axis = "elbow" }\n', 2, "unknown axis 'elbow'"),
    ('[joints]\nHead = { side = "left" }\n', 2, "expected { limb"),
    ('[joint]\nHead = { limb = "torso" }\n', 1, "unknown entry 'joint'"),
    ('[bends]\nleft_arm = Left_Arm1\n', 2, "not valid TOML"),
])
def test_a_bad_roles_file_is_one_line_naming_file_and_line(robot_path: Path, text: str, line: int,
                                                           message: str,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    folder = _khr_copy(robot_path, "badkhr", text)
    with pytest.raises(RolesFileError) as e:
        robot_roles("badkhr")
    msg = str(e.value)
    assert msg.startswith(f"{folder / ROLES_FILE}:{line}: ") and message in msg, msg
    assert "\n" not in str(e.value)
    assert main(["robots", "check", str(folder), "--json"]) == 1  # check refuses it, and so does add
    found = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["roles file"]
    assert found["status"] == "refused" and message in found["message"]
    assert main(["robots", "add", str(folder), "--name", "badkhr2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
