"""Reliability of the robot-file entry points: URDF (+ sidecar), TOML drive constants.

One parametrised case per bad input (issue 20, items 4, 8, 9 and deliverable 3). Each
asserts a clean :class:`kinematics.RobotModelError` (a ``ValueError``) whose one-line
message names the file and the element/key and the offending value; none may load, and
none may leak a parser-internal message (``'NoneType' object has no attribute``).

The base file is ``tests/data/kr16_2.urdf`` (a valid 6-joint arm, see
``tests/data/README.md``), checked first against the TOML model of the same robot:
FK at random joint angles to 1e-12 m (an independent DH product against the URDF's
joint-frame chain), limits exactly, and RNE torques to 1e-9 N·m.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import kinematics
from kinematics import DriveTrain, RobotModelError

DATA = Path(__file__).parent / "data"
KR16 = (DATA / "kr16_2.urdf").read_text()
KR16_SIDECAR = (DATA / "kr16_2.limits.toml").read_text()
ROBOTS = Path(kinematics.__file__).parent / "robots"
RB08A3 = (ROBOTS / "rb08a3.toml").read_text()
PUMA = (ROBOTS / "puma560.toml").read_text()


def _write(tmp_path: Path, text, sidecar: str | None = KR16_SIDECAR, name="arm.urdf") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    if sidecar is not None:
        (tmp_path / f"{path.stem}.limits.toml").write_text(sidecar)
    return path


def _edited(text: str, old: str, new: str, count: int = 1) -> str:
    assert text.count(old) == count, old
    return text.replace(old, new)


def _joint(text: str, joint: str, old: str, new: str) -> str:
    """Replace ``old`` by ``new`` inside the ``<joint name=joint>`` element only."""
    start = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", start)
    block = text[start:end]
    assert block.count(old) == 1, (joint, old)
    return text[:start] + block.replace(old, new) + text[end:]


def _limit(joint: str, attribute: str, value: str) -> str:
    return re.sub(
        rf'(<joint name="{joint}".*?<limit[^>]*?{attribute}=")[^"]*(")',
        rf"\g<1>{value}\g<2>",
        KR16,
        count=1,
        flags=re.S,
    )


def _line_of(text: str, marker: str, occurrence: int = -1) -> int:
    starts = [m.start() for m in re.finditer(re.escape(marker), text)]
    return text[: starts[occurrence]].count("\n") + 1


# --- the test data itself -------------------------------------------------------------


@pytest.fixture(scope="module")
def kr16_urdf():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no placeholder-tensor warning: the data are physical
        return kinematics.load_robot(DATA / "kr16_2.urdf")


@pytest.fixture(scope="module")
def kr16_toml():
    return kinematics.load_robot("kr16_2")


def test_kr16_urdf_has_the_ros_industrial_structure(kr16_urdf):
    assert kr16_urdf.joint_names == tuple(f"joint_a{i}" for i in range(1, 7))
    assert kr16_urdf.link_names == ("base_link", *(f"link_{i}" for i in range(1, 7)), "tool0")


def test_kr16_urdf_fk_equals_the_toml_model(kr16_urdf, kr16_toml, rng):
    q = rng.uniform(*kr16_toml.limits.position.T, (200, 6))
    np.testing.assert_allclose(kr16_urdf.fk(q), kr16_toml.fk(q), rtol=0.0, atol=1e-12)


def test_kr16_urdf_limits_equal_the_toml_model(kr16_urdf, kr16_toml):
    for key in ("position", "velocity", "acceleration", "jerk", "torque"):
        np.testing.assert_array_equal(
            getattr(kr16_urdf.limits, key), getattr(kr16_toml.limits, key)
        )


def test_kr16_urdf_dynamics_equal_the_toml_model(kr16_urdf, kr16_toml, rng):
    q = rng.uniform(*kr16_toml.limits.position.T, (100, 6))
    qd, qdd = rng.normal(0.0, 2.0, (2, 100, 6))
    reference = kr16_toml.rne(q, qd, qdd)
    assert np.abs(reference).max() > 100.0  # a real load, not zeros
    np.testing.assert_allclose(kr16_urdf.rne(q, qd, qdd), reference, rtol=0.0, atol=1e-9)
    # the sidecar's [payload] is used: without it both sides lose the same 16 kg
    bare_urdf, bare_toml = kr16_urdf.with_payload(0.0), kr16_toml.with_payload(0.0)
    np.testing.assert_allclose(bare_urdf.rne(q, qd, qdd), bare_toml.rne(q, qd, qdd), atol=1e-9)
    assert np.abs(bare_toml.rne(q, qd, qdd) - reference).max() > 10.0


# --- malformed XML: refused with line and column, never recovered ----------------------

_TOOL_ORIGIN = '<origin xyz="0.158 0 0"'
_TRUNCATIONS = {
    "mid-attribute <origin xy": KR16[: KR16.index(_TOOL_ORIGIN) + len("<origin xy")],
    'mid-value xyz="0.158 0': KR16[: KR16.index(_TOOL_ORIGIN) + len('<origin xyz="0.158 0')],
    "mid-tag-name <joi": KR16[: KR16.index('<joint name="joint_a4"') + 4],
    "no </robot>": _edited(KR16, "</robot>\n", ""),
    "half the file": KR16[: len(KR16) // 2],
    "inside the header comment": KR16[:200],
    "empty file": "",
    "prolog only": '<?xml version="1.0"?>\n',
}
_MALFORMED = {
    "mismatched end tag": KR16.replace("</joint>", "</jiont>", 1),
    "unquoted attribute": _edited(KR16, 'name="joint_a1"', "name=joint_a1"),
    "duplicate attribute": _edited(
        KR16, '<origin xyz="0 0 0.675"', '<origin xyz="0 0 0.675" xyz="0"'
    ),
    "two root elements": KR16 + '<robot name="second"/>\n',
    "text after the root": KR16 + "trailing\n",
    "random bytes": bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8)),
    "invalid UTF-8": _edited(KR16, 'name="kuka_kr16_2"', 'name="kuka_\xff"').encode("latin-1"),
    "undefined entity": _edited(KR16, 'name="kuka_kr16_2"', 'name="&foo;"'),
    "external entity": _edited(
        KR16,
        '<robot name="kuka_kr16_2">',
        '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n<robot name="&x;">',
    ),
    "external DTD": _edited(
        KR16,
        '<robot name="kuka_kr16_2">',
        '<!DOCTYPE robot SYSTEM "http://example.com/urdf.dtd">\n<robot name="kuka_kr16_2">',
    ),
    "entity expansion bomb": _edited(
        KR16,
        '<robot name="kuka_kr16_2">',
        '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
        + "".join(
            f'<!ENTITY {b} "{("&" + a + ";") * 10}">'
            for a, b in zip("abcdefgh", "bcdefghi", strict=True)
        )
        + ']>\n<robot name="&i;">',
    ),
    "parameter entity": _edited(
        KR16,
        '<robot name="kuka_kr16_2">',
        '<!DOCTYPE robot [<!ENTITY % p SYSTEM "http://example.com/p.dtd"> %p;]>\n<robot name="r">',
    ),
}


@pytest.mark.parametrize(
    "text", list({**_TRUNCATIONS, **_MALFORMED}.values()), ids=list({**_TRUNCATIONS, **_MALFORMED})
)
def test_malformed_xml_is_refused_with_line_and_column(tmp_path, text):
    path = _write(tmp_path, text)
    with pytest.raises(RobotModelError) as info:
        kinematics.load_robot(path)
    message = str(info.value)
    match = re.fullmatch(
        rf"not a readable URDF: {re.escape(str(path))}: line (\d+), column (\d+): (.+)", message
    )
    assert match, message
    size = text.decode("latin-1") if isinstance(text, bytes) else text
    assert 1 <= int(match[1]) <= size.count("\n") + 1 and int(match[2]) >= 1
    assert "NoneType" not in message and "\n" not in message


def test_truncation_mid_attribute_names_its_line(tmp_path):
    text = _TRUNCATIONS["mid-attribute <origin xy"]
    path = _write(tmp_path, text)
    line = _line_of(KR16, _TOOL_ORIGIN)
    with pytest.raises(RobotModelError, match=rf": line {line}, column \d+: unclosed token$"):
        kinematics.load_robot(path)


# --- well-formed XML that yourdfpy would misread --------------------------------------

_NAN_INERTIAL = _edited(
    KR16, '<origin xyz="0.3 0 0" rpy="0 0 0"/>', '<origin xyz="0.3 nan 0" rpy="0 0 0"/>'
)
_TREE = [
    # id, text, expected message (after "<file>: line L: ")
    (
        "duplicate link",
        _edited(KR16, '<link name="tool0"/>', '<link name="link_3"/>\n<link name="tool0"/>'),
        r"duplicate link name 'link_3' \(first declared on line \d+\)",
    ),
    (
        "duplicate joint",
        _edited(KR16, 'joint name="joint_a5"', 'joint name="joint_a4"'),
        r"duplicate joint name 'joint_a4'",
    ),
    (
        "undeclared parent",
        _edited(KR16, '<parent link="link_3"/>', '<parent link="link_3x"/>'),
        r"joint 'joint_a4': parent link 'link_3x' is not declared",
    ),
    (
        "undeclared child",
        _edited(KR16, '<child link="link_4"/>', '<child link="link_9"/>'),
        r"joint 'joint_a4': child link 'link_9' is not declared",
    ),
    (
        "child of two joints",
        _edited(KR16, '<child link="base"/>', '<child link="link_1"/>'),
        r"link 'link_1' is the child of two joints, 'joint_a1' and 'base_link-base'",
    ),
    (
        "joint without parent",
        _joint(KR16, "joint_a3", '<parent link="link_2"/>', ""),
        r"joint 'joint_a3' needs exactly one <parent link=...>",
    ),
    (
        "joint without type",
        _edited(KR16, '"joint_a2" type="revolute"', '"joint_a2"'),
        r"joint 'joint_a2' has no type",
    ),
    (
        "link without name",
        _edited(KR16, '<link name="base"/>', '<link name="base"/><link/>'),
        r"a <link> without a name",
    ),
    (
        "root not <robot>",
        _edited(KR16.replace("</robot>", "</model>"), "<robot ", "<model "),
        r"the root element is <model>",
    ),
    (
        "xyz with 4 numbers",
        _joint(KR16, "joint_a4", 'xyz="0.67 0 -0.035"', 'xyz="0.3 0 0.1 7"'),
        r"joint 'joint_a4' <origin xyz='0.3 0 0.1 7'>: needs 3 number\(s\), got 4",
    ),
    (
        "xyz with 2 numbers",
        _joint(KR16, "joint_a2", 'xyz="0.26 0 0"', 'xyz="0.26 0"'),
        r"joint 'joint_a2' <origin xyz='0.26 0'>: needs 3 number\(s\), got 2",
    ),
    (
        "rpy not numbers",
        _joint(KR16, "joint_a3", 'rpy="0 0 0"', 'rpy="0 a 0"'),
        r"joint 'joint_a3' <origin rpy='0 a 0'>: not a number",
    ),
    (
        "axis NaN",
        _joint(KR16, "joint_a5", 'axis xyz="0 1 0"', 'axis xyz="0 nan 0"'),
        r"joint 'joint_a5' <axis xyz='0 nan 0'>: must be finite",
    ),
    (
        "two origins",
        _joint(KR16, "joint_a5", "<origin ", '<origin xyz="1 0 0"/><origin '),
        r"joint 'joint_a5' has 2 <origin> elements; one is allowed",
    ),
    (
        "limit lower NaN",
        _limit("joint_a2", "lower", "nan"),
        r"joint 'joint_a2' <limit lower='nan'>: must be finite",
    ),
    (
        "limit upper +inf",
        _limit("joint_a3", "upper", "inf"),
        r"joint 'joint_a3' <limit upper='inf'>: must be finite",
    ),
    (
        "limit lower -inf",
        _limit("joint_a1", "lower", "-inf"),
        r"joint 'joint_a1' <limit lower='-inf'>: must be finite",
    ),
    (
        "limit velocity NaN",
        _limit("joint_a6", "velocity", "NaN"),
        r"joint 'joint_a6' <limit velocity='NaN'>: must be finite",
    ),
    (
        "limit velocity +inf",
        _limit("joint_a6", "velocity", "+inf"),
        r"joint 'joint_a6' <limit velocity='\+inf'>: must be finite",
    ),
    (
        "limit effort NaN",
        _limit("joint_a4", "effort", "nan"),
        r"joint 'joint_a4' <limit effort='nan'>: must be finite",
    ),
    (
        "limit effort -200 (all joints)",
        KR16.replace('effort="0"', 'effort="-200"'),
        r"joint 'joint_a1' <limit effort='-200'>: must be >= 0",
    ),
    (
        "limit velocity negative",
        _limit("joint_a2", "velocity", "-1"),
        r"joint 'joint_a2' <limit velocity='-1'>: must be >= 0",
    ),
    (
        "inertial origin NaN",
        _NAN_INERTIAL,
        r"link 'link_2' <inertial> <origin xyz='0.3 nan 0'>: must be finite",
    ),
    (
        "inertial mass NaN",
        _edited(KR16, '<mass value="35.0"/>', '<mass value="nan"/>'),
        r"link 'link_3' <inertial> <mass value='nan'>: must be finite",
    ),
    (
        "inertial mass negative",
        _edited(KR16, '<mass value="35.0"/>', '<mass value="-35"/>'),
        r"link 'link_3' <inertial> <mass value='-35'>: must be within \[0, 100000\] kg",
    ),
    (
        "inertial mass 1e300",
        _edited(KR16, '<mass value="35.0"/>', '<mass value="1e300"/>'),
        r"link 'link_3' <inertial> <mass value='1e300'>: must be within \[0, 100000\] kg",
    ),
    (
        "inertia inf",
        _edited(KR16, 'ixx="0.324"', 'ixx="inf"'),
        r"link 'link_2' <inertial> <inertia ixx='inf'>: must be finite",
    ),
    (
        "two inertials",
        _edited(KR16, '  <link name="link_5">', '  <link name="link_5"><inertial/>'),
        r"link 'link_5' has 2 <inertial> elements; one is allowed",
    ),
]


@pytest.mark.parametrize("text, message", [c[1:] for c in _TREE], ids=[c[0] for c in _TREE])
def test_bad_urdf_content_is_refused_naming_element_and_value(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(RobotModelError, match=rf"^{re.escape(str(path))}: line \d+: {message}"):
        kinematics.load_robot(path)


def test_an_error_line_is_the_offending_elements(tmp_path):
    path = _write(tmp_path, _NAN_INERTIAL)
    line = _line_of(_NAN_INERTIAL, "0.3 nan 0")
    with pytest.raises(RobotModelError, match=rf": line {line}: link 'link_2'"):
        kinematics.load_robot(path)


# --- the sidecar ----------------------------------------------------------------------

_DRIVE = "[drive]\ngear_ratio = [100.0, 100.0, 100.0, 50.0, 50.0, 50.0]\n"
_SIDECAR = [
    (
        "misspelt top-level key",
        _edited(KR16_SIDECAR, "acceleration =", "acceleraton ="),
        r"key 'acceleraton': unknown key; did you mean 'acceleration'\?",
    ),
    (
        "misspelt drive key",
        KR16_SIDECAR + _DRIVE.replace("gear_ratio", "gear_ration"),
        r"key 'drive.gear_ration': unknown key; did you mean 'gear_ratio'\?",
    ),
    (
        "table [dynamic]",
        _edited(KR16_SIDECAR, "\n[dynamics]\n", "\n[dynamic]\n"),
        r"key 'dynamic': unknown key; did you mean 'dynamics'\?",
    ),
    (
        "[drives] without the gear ratios it needs",
        KR16_SIDECAR + "[drives]\ntorque_constant_Nm_per_A = [1, 1, 1, 1, 1, 1]\n",
        r"key 'drive.gear_ratio': is missing: the electrical drive model needs the real gear",
    ),
    (
        "[drives] key misspelt",
        KR16_SIDECAR + "[drives]\nresistence_ohm = [1, 1, 1, 1, 1, 1]\n",
        r"key 'drives.resistence_ohm': unknown key; did you mean 'resistance_ohm'\?",
    ),
    (
        "link inertias in [dynamics]",
        _edited(KR16_SIDECAR, "\n[dynamics]\n", "\n[dynamics]\nlink = []\n"),
        r"key 'dynamics.link': unknown key; allowed keys: gravity_m_s2",
    ),
    (
        "misspelt payload key",
        _edited(KR16_SIDECAR, "mass_kg = 16.0", "mas_kg = 16.0"),
        r"key 'payload.mas_kg': unknown key; did you mean 'mass_kg'\?",
    ),
    (
        "drive not a table",
        _edited(KR16_SIDECAR, "\n[dynamics]\n", "\ndrive = 3\n[dynamics]\n"),
        r"key 'drive': must be a table, got int 3",
    ),
    (
        "acceleration NaN",
        _edited(KR16_SIDECAR, "[ 520.0,  520.0", "[ nan,  520.0"),
        r"key 'acceleration': contains a non-finite value",
    ),
    (
        "jerk +inf",
        _edited(KR16_SIDECAR, "[2600.0, 2600.0", "[inf, 2600.0"),
        r"key 'jerk': contains a non-finite value",
    ),
    (
        "torque -200 (all joints)",
        _edited(
            KR16_SIDECAR,
            "[1400.0, 1800.0,  410.0,   52.0,   51.0,   26.0]",
            "[-200.0, -200.0, -200.0, -200.0, -200.0, -200.0]",
        ),
        None,
    ),
    (
        "gear ratio 1e-300",
        KR16_SIDECAR + _DRIVE.replace("[100.0,", "[1e-300,"),
        r"key 'drive.gear_ratio': gear_ratio of joint 1 must be in magnitude within "
        r"\[0.1, 10000\] \(a sane physical range\), got 1e-300",
    ),
    (
        "motor inertia 1e3",
        KR16_SIDECAR + _DRIVE + "motor_inertia_kg_m2 = [0, 0, 1e3, 0, 0, 0]\n",
        r"key 'drive.motor_inertia_kg_m2': motor_inertia_kg_m2 of joint 3 must be within "
        r"\[0, 10\] kg m\^2 .*got 1000.0",
    ),
    (
        "viscous 1e300",
        KR16_SIDECAR + _DRIVE + "viscous_Nm_s_rad = [1e300, 0, 0, 0, 0, 0]\n",
        r"key 'drive.viscous_Nm_s_rad'.*got 1e\+300",
    ),
    (
        "gravity 1e3",
        _edited(KR16_SIDECAR, "[0.0, 0.0, -9.81]", "[0.0, 0.0, -1e3]"),
        r"key 'dynamics.gravity_m_s2': gravity_m_s2 has magnitude 1000.0 m/s\^2, above",
    ),
    (
        "payload 1e9 kg",
        _edited(KR16_SIDECAR, "mass_kg = 16.0", "mass_kg = 1e9"),
        r"key 'payload.mass_kg': payload: mass 1000000000.0 kg is above the sane maximum",
    ),
    (
        "angle unit grad",
        _edited(KR16_SIDECAR, '"deg"', '"grad"'),
        r"key 'angle_unit': unknown unit 'grad'",
    ),
    (
        "acceleration of 5 joints",
        _edited(KR16_SIDECAR, "[ 520.0,  520.0,", "[ 520.0,"),
        r"key 'acceleration': must have shape \(6\)",
    ),
]


@pytest.mark.parametrize(
    "sidecar, message", [c[1:] for c in _SIDECAR], ids=[c[0] for c in _SIDECAR]
)
def test_bad_sidecar_is_refused_naming_file_and_key(tmp_path, sidecar, message):
    path = _write(tmp_path, KR16, sidecar)
    file = re.escape(str(tmp_path / "arm.limits.toml"))
    if message is None:  # the negative-torque message names the sidecar's key instead
        message = (
            rf"joint\(s\) \['joint_a1', .*'joint_a6'\] have a negative torque limit "
            rf"\('torque' in {file}: -200.0 N m\)"
        )
        with pytest.raises(RobotModelError, match=rf"^{re.escape(str(path))}: {message}"):
            kinematics.load_robot(path)
        return
    with pytest.raises(RobotModelError, match=rf"^{file}: {message}"):
        kinematics.load_robot(path)


def test_negative_effort_without_override_is_named_as_negative(tmp_path):
    """All efforts −200: the message says negative, not 'effort 0 but others do not'."""
    sidecar = KR16_SIDECAR.replace("torque ", "# torque ")
    path = _write(tmp_path, KR16.replace('effort="0"', 'effort="-200"'), sidecar)
    with pytest.raises(RobotModelError, match=r"<limit effort='-200'>: must be >= 0") as info:
        kinematics.load_robot(path)
    assert "others do not" not in str(info.value)


# --- the sidecar's name: Path.stem + ".limits.toml", whatever the suffix's case -------


def test_upper_case_suffix_finds_the_sidecar_the_message_names(tmp_path):
    path = _write(tmp_path, KR16, None, name="ARM.URDF")
    with pytest.raises(RobotModelError) as info:
        kinematics.load_robot(path)
    named = re.search(r" in (\S+\.limits\.toml) ", str(info.value))
    assert named and Path(named[1]) == tmp_path / "ARM.limits.toml", str(info.value)
    Path(named[1]).write_text(KR16_SIDECAR)  # write the file the message asked for: it is read
    robot = kinematics.load_robot(path)
    np.testing.assert_allclose(robot.limits.acceleration[0], math.radians(520.0), rtol=1e-15)


def test_to_urdf_writes_the_sidecar_load_urdf_reads(tmp_path, rng, rb08a3):
    path = rb08a3.to_urdf(tmp_path / "rb.urdf")
    assert (tmp_path / "rb.limits.toml").is_file()
    q = rng.uniform(*rb08a3.limits.position.T, (20, 6))
    np.testing.assert_allclose(kinematics.load_robot(path).fk(q), rb08a3.fk(q), atol=1e-12)


def test_to_urdf_accepts_an_upper_case_suffix_as_load_robot_does(tmp_path, rng, rb08a3):
    path = rb08a3.to_urdf(tmp_path / "ARM.URDF")  # load_robot reads any case; so does to_urdf
    assert path == tmp_path / "ARM.URDF" and (tmp_path / "ARM.limits.toml").is_file()
    reloaded = kinematics.load_robot(path)
    np.testing.assert_array_equal(reloaded.limits.jerk, rb08a3.limits.jerk)  # sidecar read
    q = rng.uniform(*rb08a3.limits.position.T, (20, 6))
    np.testing.assert_allclose(reloaded.fk(q), rb08a3.fk(q), atol=1e-12)


# --- drive and dynamics constants of robot files: sane physical ranges -----------------

_CONSTANTS = [
    # id, text, expected key, value as printed
    (
        "kt 1e-300",
        RB08A3,
        "torque_constant_Nm_per_A = [0.50,",
        "torque_constant_Nm_per_A = [1e-300,",
        "drives.torque_constant_Nm_per_A",
        "1e-300",
    ),
    (
        "kt 1e300",
        RB08A3,
        "torque_constant_Nm_per_A = [0.50,",
        "torque_constant_Nm_per_A = [1e300,",
        "drives.torque_constant_Nm_per_A",
        "1e+300",
    ),
    (
        "resistance 1e300",
        RB08A3,
        "resistance_ohm           = [1.27,",
        "resistance_ohm = [1e300,",
        "drives.resistance_ohm",
        "1e+300",
    ),
    (
        "efficiency 1e-300",
        RB08A3,
        "amplifier_efficiency     = [0.95,",
        "amplifier_efficiency = [1e-300,",
        "drives.amplifier_efficiency",
        "1e-300",
    ),
    (
        "idle power 1e300",
        RB08A3,
        "bus_idle_power_W = 60.0",
        "bus_idle_power_W = 1e300",
        "drives.bus_idle_power_W",
        "1e+300",
    ),
    (
        "gear ratio 1e-300",
        RB08A3,
        "gear_ratio = [121.0,",
        "gear_ratio = [1e-300,",
        "dynamics.drive.gear_ratio",
        "1e-300",
    ),
    (
        "gear ratio -1e300",
        RB08A3,
        "gear_ratio = [121.0,",
        "gear_ratio = [-1e300,",
        "dynamics.drive.gear_ratio",
        "-1e+300",
    ),
    (
        "motor inertia 1e300",
        PUMA,
        "motor_inertia_kg_m2 = [ 200e-6,",
        "motor_inertia_kg_m2 = [ 1e300,",
        "dynamics.drive.motor_inertia_kg_m2",
        "1e+300",
    ),
    (
        "viscous 1e300",
        PUMA,
        "viscous_Nm_s_rad    = [ 1.48e-3,",
        "viscous_Nm_s_rad = [ 1e300,",
        "dynamics.drive.viscous_Nm_s_rad",
        "1e+300",
    ),
    (
        "coulomb + 1e300",
        PUMA,
        "coulomb_positive_Nm = [ 0.395,",
        "coulomb_positive_Nm = [ 1e300,",
        "dynamics.drive.coulomb_positive_Nm",
        "1e+300",
    ),
    (
        "coulomb - -1e300",
        PUMA,
        "coulomb_negative_Nm = [-0.435,",
        "coulomb_negative_Nm = [-1e300,",
        "dynamics.drive.coulomb_negative_Nm",
        "-1e+300",
    ),
    (
        "gravity 1e300",
        RB08A3,
        "gravity_m_s2 = [0.0, 0.0, -9.81]",
        "gravity_m_s2 = [0.0, 0.0, -1e300]",
        "dynamics.gravity_m_s2",
        "1e+300",
    ),
    (
        "link mass 1e300",
        RB08A3,
        "mass_kg = 35.0",
        "mass_kg = 1e300",
        r"dynamics.link[1].mass_kg",
        "1e+300",
    ),
    ("payload mass 1e300", RB08A3, "mass_kg = 8.0", "mass_kg = 1e300", "payload.mass_kg", "1e+300"),
]


@pytest.mark.parametrize(
    "base, old, new, key, value", [c[1:] for c in _CONSTANTS], ids=[c[0] for c in _CONSTANTS]
)
def test_absurd_drive_and_dynamics_constants_are_refused(tmp_path, base, old, new, key, value):
    path = tmp_path / "robot.toml"
    path.write_text(_edited(base, old, new))
    with pytest.raises(RobotModelError) as info:
        kinematics.load_robot(path)
    message = str(info.value)
    assert message.startswith(f"{path}: key '{key}': "), message
    assert value in message and ("sane" in message), message


def test_drive_train_in_code_refuses_a_tiny_torque_constant(rb08a3):
    with pytest.raises(
        ValueError,
        match=r"^torque_constant_Nm_per_A of joint 2 must be within "
        r"\[0.001, 100\] N m/A \(a sane physical range\), got 1e-300$",
    ):
        DriveTrain.from_dynamics(rb08a3.dynamics, [0.5, 1e-300, 0.5, 0.5, 0.5, 0.5], np.ones(6))


def test_the_shipped_robots_are_inside_the_ranges():
    for name in ("rb08a3", "puma560", "kr16_2", "irb2400", "lrmate200id"):
        kinematics.load_robot(name)


def test_a_file_lxml_cannot_read_is_refused_not_recovered(tmp_path):
    """Expat takes 300 nested elements; lxml stops at depth 256 and yourdfpy recovers."""
    deep = "<x>" * 300 + "</x>" * 300
    text = _edited(KR16, '<link name="base_link"/>', f'<link name="base_link">{deep}</link>')
    path = _write(tmp_path, text)
    with pytest.raises(
        RobotModelError,
        match=rf"^not a readable URDF: {re.escape(str(path))}: yourdfpy read 1 links and 0 "
        r"joints of the 9 and 8 in the file$",
    ):
        kinematics.load_robot(path)
