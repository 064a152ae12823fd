"""MJCF of the cell's robot: a UR5e-like 6-DOF arm carrying a suction tool or a parallel-jaw gripper.

The kinematic chain follows the public UR5e parameters (d1 0.163, a2 0.425,
a3 0.392, d4 0.127, d5 0.1, d6 0.1 m) in the body layout MuJoCo Menagerie
uses, with links drawn as capsules. Link geoms are in geom group 1 and carry
contype 2 / conaffinity 1, so they collide with the world and the parts but
not with each other (adjacent capsules overlap by design).

The tool frame (site ``tcp``) sits on the suction cup's lip, or midway between
the jaw's finger tips, with its +z axis pointing out of the tool, the direction
of approach; the jaw's fingers close along its x axis. The stereo pair and the
ring-lit centre camera look along +z too, for either tool.

The jaw: two fingers on slide joints (``jaw_left``/``jaw_right``, each the
distance of its pad from the tool axis, so the opening is their sum), kept
symmetric by a joint equality and driven by two integrated-velocity servos
(the control is the pads' speed, the servo's set point integrates it) whose
force limit bounds the squeeze: closing on a part, the set point runs on to
the closed end and the servo saturates at ``jaw_force_n``.
"""

from __future__ import annotations

from binpick.cell.sim.config import ToolGeometry

ARM_JOINTS: tuple[str, ...] = (
    "shoulder_pan",
    "shoulder_lift",
    "elbow",
    "wrist_1",
    "wrist_2",
    "wrist_3",
)


def _camera_quat_along_tool_z() -> str:
    # MuJoCo cameras look along their frame's -z; flip 180 deg about x so the
    # optical axis is the tool's +z and the image's "up" is the tool's -y.
    return "0 1 0 0"


JAW_JOINTS: tuple[str, str] = ("jaw_left", "jaw_right")
JAW_PADS: tuple[str, str] = ("jaw_pad_left", "jaw_pad_right")
PALM_THICKNESS_M = 0.02
# Rubber-like pads: friction above the parts' 0.8 (the pair takes the larger), torsional
# friction (condim 4) so a part held off its centre of mass does not spin about the pad normal.
PAD_FRICTION = "1.2 0.01 0.0005"
PAD_CONDIM = 4
PAD_SOLREF = "0.004 1"
FINGER_MASS_KG = 0.05
FINGER_ARMATURE_KG = 0.1  # reflected inertia of the finger drive; keeps the stiff servo stable at dt 2 ms
JAW_SERVO_KP_N_M = 10000.0  # saturates at the 40 N default limit 4 mm past contact


def _cup_xml(tool: ToolGeometry) -> str:
    cup_center_z = tool.lip_offset_m - tool.cup_height_m / 2
    return f"""
                <body name="cup" pos="0 0 {cup_center_z:.4f}">
                  <inertial mass="0.02" pos="0 0 0" diaginertia="1e-6 1e-6 1e-6"/>
                  <geom name="cup" type="cylinder" size="{tool.cup_radius_m} {tool.cup_height_m / 2:.4f}"
                        rgba="0.15 0.15 0.15 1" margin="0" gap="0.005" friction="1.2 0.02 0.002"
                        solref="0.004 1"/>
                </body>"""


def _jaw_xml(tool: ToolGeometry, jaw_joints: bool) -> str:
    """Palm and two fingers; finger tips at ``lip_offset_m``. Without ``jaw_joints`` the
    fingers are fixed at the open end (the inverse-kinematics model: six joints only)."""
    palm_z = tool.lip_offset_m - tool.finger_length_m  # palm face, where the fingers start
    half_open = tool.jaw_max_opening_m / 2
    t, w, fl = tool.finger_thickness_m, tool.finger_width_m, tool.finger_length_m
    palm_hx = half_open + t + 0.004
    # The palm is kept as narrow as the fingers across the closing direction: it hides
    # part of the centre camera's view (that camera sits 35 mm off the axis in +y).
    fingers = []
    for side, sign in (("left", 1), ("right", -1)):
        joint = (f'<joint name="jaw_{side}" type="slide" axis="{sign} 0 0" range="{tool.jaw_min_opening_m / 2:.5f} '
                 f'{half_open:.5f}" damping="2" armature="{FINGER_ARMATURE_KG}"/>') if jaw_joints else ""
        # Body origin on the tool axis: the joint value is the pad's distance from the axis.
        x0 = 0.0 if jaw_joints else sign * half_open
        fingers.append(f"""
                <body name="finger_{side}" pos="{x0:.5f} 0 {palm_z:.5f}" gravcomp="1">
                  {joint}
                  <inertial mass="{FINGER_MASS_KG}" pos="{sign * t / 2:.5f} 0 {fl / 2:.5f}" diaginertia="1e-5 1e-5 1e-5"/>
                  <geom name="jaw_pad_{side}" type="box" size="{t / 2:.5f} {w / 2:.5f} {fl / 2:.5f}"
                        pos="{sign * t / 2:.5f} 0 {fl / 2:.5f}" rgba="0.18 0.18 0.2 1" friction="{PAD_FRICTION}"
                        condim="{PAD_CONDIM}" solref="{PAD_SOLREF}"/>
                </body>""")
    return f"""
                <geom name="palm" type="box" size="{palm_hx:.5f} {w / 2 + 0.002:.5f} {PALM_THICKNESS_M / 2}"
                      pos="0 0 {palm_z - PALM_THICKNESS_M / 2:.5f}" rgba="0.25 0.25 0.27 1"/>{"".join(fingers)}"""


def _rod_end_z(tool: ToolGeometry) -> float:
    """Where the rod from the flange ends: at the cup's top, or at the palm's back."""
    if tool.kind == "jaw":
        return tool.lip_offset_m - tool.finger_length_m - PALM_THICKNESS_M
    return tool.lip_offset_m - tool.cup_height_m


def robot_body_xml(tool: ToolGeometry, wrist_camera_fovy_deg: dict[str, float], jaw_joints: bool = True) -> str:
    """The arm + tool ``<body>`` tree, to be placed inside ``<worldbody>``.

    Args:
        tool: tool kind and dimensions.
        wrist_camera_fovy_deg: vertical field of view per wrist camera name of
            the render canvas ('wrist_left', 'wrist_right', 'wrist_center').
        jaw_joints: give the jaw's fingers their slide joints (False: fixed fingers,
            for the arm-only kinematics model).
    """
    half_b = tool.stereo_baseline_m / 2
    cam_z = tool.camera_offset_m
    rod_len = _rod_end_z(tool) - 0.02
    end = _jaw_xml(tool, jaw_joints) if tool.kind == "jaw" else _cup_xml(tool)
    q = _camera_quat_along_tool_z()
    cams = wrist_camera_fovy_deg
    return f"""
<body name="base" quat="0 0 0 -1" childclass="arm">
  <geom type="cylinder" size="0.075 0.05" pos="0 0 0.05" rgba="0.3 0.3 0.32 1"/>
  <body name="shoulder_link" pos="0 0 0.163" gravcomp="1" sleep="never">
    <inertial mass="3.7" pos="0 0 0" diaginertia="0.0102675 0.0102675 0.00666"/>
    <joint name="shoulder_pan" axis="0 0 1" range="-6.2832 6.2832" damping="5"/>
    <geom type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.06" rgba="0.55 0.6 0.65 1"/>
    <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0" gravcomp="1">
      <inertial mass="8.393" pos="0 0 0.2125" diaginertia="0.133886 0.133886 0.0151074"/>
      <joint name="shoulder_lift" axis="0 1 0" range="-6.2832 6.2832" damping="5"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.425" size="0.05" rgba="0.55 0.6 0.65 1"/>
      <body name="forearm_link" pos="0 -0.131 0.425" gravcomp="1">
        <inertial mass="2.275" pos="0 0 0.196" diaginertia="0.0311796 0.0311796 0.004095"/>
        <joint name="elbow" axis="0 1 0" range="-3.1416 3.1416" damping="5"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.392" size="0.04" rgba="0.55 0.6 0.65 1"/>
        <body name="wrist_1_link" pos="0 0 0.392" quat="1 0 1 0" gravcomp="1">
          <inertial mass="1.219" pos="0 0.127 0" diaginertia="0.0025599 0.0025599 0.0021942"/>
          <joint name="wrist_1" axis="0 1 0" range="-6.2832 6.2832" damping="2"/>
          <geom type="capsule" fromto="0 0.0 0 0 0.11 0" size="0.035" rgba="0.4 0.45 0.5 1"/>
          <body name="wrist_2_link" pos="0 0.127 0" gravcomp="1">
            <inertial mass="1.219" pos="0 0 0.1" diaginertia="0.0025599 0.0025599 0.0021942"/>
            <joint name="wrist_2" axis="0 0 1" range="-6.2832 6.2832" damping="2"/>
            <geom type="capsule" fromto="0 0 0.0 0 0 0.09" size="0.035" rgba="0.4 0.45 0.5 1"/>
            <body name="wrist_3_link" pos="0 0 0.1" gravcomp="1">
              <inertial mass="0.1889" pos="0 0.0771 0" diaginertia="0.000132134 0.000132134 0.0001791"/>
              <joint name="wrist_3" axis="0 1 0" range="-6.2832 6.2832" damping="2"/>
              <geom type="cylinder" fromto="0 0.0 0 0 0.09 0" size="0.035" rgba="0.3 0.3 0.32 1"/>
              <body name="tool" pos="0 0.1 0" quat="-1 1 0 0" gravcomp="1">
                <inertial mass="0.6" pos="0 0 0.06" diaginertia="0.002 0.002 0.001"/>
                <geom name="flange" type="cylinder" size="0.04 0.008" pos="0 0 0.008" rgba="0.2 0.2 0.22 1"/>
                <geom name="camera_bar" type="box" size="{half_b + 0.025:.4f} 0.018 0.012"
                      pos="0 0 {cam_z - 0.014:.4f}" rgba="0.12 0.12 0.13 1"/>
                <geom name="rod" type="cylinder" size="{tool.rod_radius_m} {rod_len / 2:.4f}"
                      pos="0 0 {0.02 + rod_len / 2:.4f}" rgba="0.7 0.7 0.72 1"/>
                <camera name="wrist_left" pos="{-half_b:.4f} 0 {cam_z}" quat="{q}" fovy="{cams['wrist_left']:.6f}"/>
                <camera name="wrist_right" pos="{half_b:.4f} 0 {cam_z}" quat="{q}" fovy="{cams['wrist_right']:.6f}"/>
                <camera name="wrist_center" pos="0 {tool.center_camera_offset_y_m} {cam_z}" quat="{q}"
                        fovy="{cams['wrist_center']:.6f}"/>
                <light name="ring_light" pos="0 {tool.center_camera_offset_y_m} {cam_z + 0.005}" dir="0 0 1"
                       mode="fixed" directional="false" cutoff="70" exponent="2" diffuse="0 0 0"
                       specular="0 0 0" castshadow="false" attenuation="1 0 2"/>
                <site name="stereo_center" pos="0 0 {cam_z}" size="0.004" rgba="0 0 1 0" group="5"/>{end}
                <site name="tcp" pos="0 0 {tool.lip_offset_m:.4f}" size="0.004" rgba="1 0 0 0" group="5"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>
"""


def arm_defaults_xml() -> str:
    """``<default>`` class for the arm's joints, geoms and servos."""
    return """
<default class="arm">
  <joint armature="0.1" limited="true"/>
  <geom group="1" contype="2" conaffinity="1" density="0" friction="0.8 0.01 0.001"/>
  <position ctrlrange="-6.2832 6.2832"/>
</default>
"""


def arm_actuators_xml(tool: ToolGeometry, suction_gain_n: float) -> str:
    """Joint position servos (kp 2000, wrist 500, critically damped) and the tool's drive:
    the cup's adhesion, or the jaw's two force-limited finger servos."""
    lines = []
    for name in ARM_JOINTS:
        kp = 500 if name.startswith("wrist") else 2000
        lines.append(
            f'<position name="{name}" joint="{name}" kp="{kp}" dampratio="1" class="arm"/>'
        )
    if tool.kind == "jaw":
        lines += _jaw_actuators(tool)
    else:
        lines.append(f'<adhesion name="suction" body="cup" ctrlrange="0 1" gain="{suction_gain_n}"/>')
    return "\n".join(lines)


def _jaw_actuators(tool: ToolGeometry) -> list[str]:
    # ctrl: pad speed (m/s, + opens); the set point integrates it within the stroke.
    v = tool.jaw_closing_speed_m_s / 2
    lo, hi = tool.jaw_min_opening_m / 2, tool.jaw_max_opening_m / 2
    return [
        f'<intvelocity name="{j}" joint="{j}" kp="{JAW_SERVO_KP_N_M}" dampratio="1" ctrlrange="{-v:.5f} {v:.5f}" '
        f'actrange="{lo:.5f} {hi:.5f}" forcerange="{-tool.jaw_force_n} {tool.jaw_force_n}"/>'
        for j in JAW_JOINTS
    ]


def tool_equalities_xml(tool: ToolGeometry, part_ids: list[int]) -> str:
    """The vacuum's welds to every part (suction), or the coupling that keeps the fingers symmetric (jaw)."""
    if tool.kind == "jaw":
        return f'<joint name="jaw_symmetry" joint1="{JAW_JOINTS[1]}" joint2="{JAW_JOINTS[0]}" solref="0.004 1"/>'
    # The vacuum's hold on a sealed part: switched on at the seal, off at release or overload.
    return "".join(f'<weld name="grip_{i}" body1="cup" body2="part_{i}" active="false" solref="0.005 1"/>'
                   for i in part_ids)


def arm_only_model_xml(tool: ToolGeometry) -> str:
    """A model with nothing but the robot (six joints): used for inverse kinematics (mink)."""
    fovy = {"wrist_left": 45.0, "wrist_right": 45.0, "wrist_center": 45.0}
    return f"""
<mujoco model="binpick_arm">
  <compiler angle="radian" autolimits="true"/>
  <default>{arm_defaults_xml()}</default>
  <worldbody>{robot_body_xml(tool, fovy, jaw_joints=False)}</worldbody>
</mujoco>
"""
