#!/usr/bin/env python3
"""Write assets/urdf/locoman.urdf and assets/urdf/go1.urdf from the model figures.

The figures (masses, centres of mass, inertias, joint origins, axes and limits) are the
tables of `shared/reference/locoman-reference-spec.md` §2.2-2.3, typed in here once.
Collision shapes of the loco-manipulator links are simple primitives of our own choosing
(the spec only names meshes); everything else follows the spec.

Run from the repository root:  python3 tools/assets/make_urdf.py
"""

from pathlib import Path

PI_2 = "1.5707963267948966"

# name: (mass, com xyz, (ixx, ixy, ixz, iyy, iyz, izz))
TRUNK = (5.204, (0.0223, 0.002, -0.0005),
         (0.0168128557, -0.0002296769, -0.0002945293, 0.063009565, -4.18731e-05, 0.0716547275))
ROTOR_X = (0.089, (0.0, 0.0, 0.0), (0.000111842, 0.0, 0.0, 5.9647e-05, 0.0, 5.9647e-05))
ROTOR_Y = (0.089, (0.0, 0.0, 0.0), (5.9647e-05, 0.0, 0.0, 0.000111842, 0.0, 5.9647e-05))
FOOT = (0.06, (0.0, 0.0, 0.0), (9.600000000000001e-06, 0.0, 0.0, 9.600000000000001e-06, 0.0, 9.600000000000001e-06))
CALF = (0.135862, (0.006197, 0.001408, -0.116695),
        (0.001088793059, -2.55679e-07, 7.117814e-06, 0.001100428748, 2.077264e-06, 2.4787446e-05))

def hip(front: bool, right: bool):
    sx = -1.0 if front else 1.0  # sign of the COM x offset: front hips -, rear hips +
    sy = 1.0 if right else -1.0  # sign of the COM y offset: right hips +, left hips -
    return (0.591, (sx * 0.005657, sy * 0.008752, -0.000102),
            (0.000334008405, -sx * sy * 1.0826066e-05, -sx * 1.290732e-06,
             0.000619101213, -sy * 1.643194e-06, 0.00040057614))


def thigh(right: bool):
    sy = 1.0 if right else -1.0
    return (0.92, (-0.003342, sy * 0.018054, -0.033451),
            (0.004431760472, sy * -5.7496807e-05, -0.000218457134, 0.004485671726, sy * -0.000572001265, 0.000740309489))

ARM = {
    "1_FR": {
        "link_1": (0.00863416475105106, (-0.00219773126121644, 0.0243160464563324, 0.00397191022683929),
                   (2.1722842345942E-06, -2.15046061302735E-07, 6.45826726963068E-07, 2.00975373063071E-06, 2.41958602625338E-07, 2.47207531933185E-06)),
        "link_2": (0.0344083946296199, (9.83364314332928E-05, 9.83364314332755E-05, -0.026549999586773),
                   (3.66188334529279E-06, 1.68068961449228E-10, 1.28134785077151E-09, 3.6618838920329E-06, -1.2813478507716E-09, 1.70194500825612E-06)),
        "link_3": (0.0183834737966981, (0.0064018098359042, -3.90017676212689E-06, -0.0255809285503741),
                   (8.82753845612401E-07, 1.37887213674392E-09, 3.41133990128341E-08, 2.36367097748995E-06, -8.40728593179785E-11, 2.56460057046731E-06)),
        "eef": (0.0278259377601935, (0.000104882475929782, 0.000138555138779549, 0.023929014785628),
                (4.89357650784539E-06, -1.02471635077391E-09, -1.81801095874302E-07, 4.41355535993267E-06, 7.72057020217287E-09, 3.34104296413481E-06)),
    },
    "2_FL": {
        "link_1": (0.0086341682803232, (-0.00219775969885004, -0.0243160967977738, 0.00397188663301826),
                   (2.17229556670787E-06, 2.15048586239943E-07, 6.45827134180044E-07, 2.00976173700504E-06, -2.41962868208989E-07, 2.47208104511084E-06)),
        "link_2": (0.0344083946296199, (0.000102501835334282, -0.000102501835334216, -0.026549999586773),
                   (3.66188334529278E-06, 1.68068961449388E-10, 4.03851008370406E-09, 3.6618838920329E-06, 4.03851008370605E-09, 1.70194500825612E-06)),
        "link_3": (0.0183834737966981, (0.00640180983590409, -3.90017676213383E-06, -0.0255809285503741),
                   (8.827538456124E-07, 1.37887213674302E-09, 3.41133990128335E-08, 2.36367097748996E-06, -8.40728593177935E-11, 2.56460057046732E-06)),
        "eef": (0.0278023758627792, (0.00010497138024106, 0.000138672538128368, 0.0239145474490836),
                (4.89310283023738E-06, -1.02469769104025E-09, -1.81800973831625E-07, 4.41308154517087E-06, 7.72058499079955E-09, 3.34011139187202E-06)),
    },
}

LEGS = [  # prefix, front, right
    ("1_FR", True, True), ("2_FL", True, False), ("3_RR", False, True), ("4_RL", False, False),
]


def fmt(x: float) -> str:
    return repr(float(x))


def inertial(spec) -> str:
    m, c, (ixx, ixy, ixz, iyy, iyz, izz) = spec
    return (f'    <inertial>\n      <origin xyz="{fmt(c[0])} {fmt(c[1])} {fmt(c[2])}" rpy="0 0 0"/>\n'
            f'      <mass value="{fmt(m)}"/>\n'
            f'      <inertia ixx="{fmt(ixx)}" ixy="{fmt(ixy)}" ixz="{fmt(ixz)}" iyy="{fmt(iyy)}" iyz="{fmt(iyz)}" izz="{fmt(izz)}"/>\n'
            '    </inertial>\n')


def geom(shape: str, xyz="0 0 0", rpy="0 0 0") -> str:
    g = f'      <origin xyz="{xyz}" rpy="{rpy}"/>\n      <geometry>\n        {shape}\n      </geometry>\n'
    return f"    <visual>\n{g}    </visual>\n    <collision>\n{g}    </collision>\n"


def link(name: str, spec=None, shapes=()) -> str:
    body = inertial(spec) if spec else ""
    for s in shapes:
        body += geom(*s)
    return f'  <link name="{name}">\n{body}  </link>\n'


def joint(name, kind, parent, child, xyz, axis=None, limit=None, extra="") -> str:
    s = f'  <joint name="{name}" type="{kind}"{extra}>\n    <origin xyz="{xyz}" rpy="0 0 0"/>\n'
    s += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    if axis:
        s += f'    <axis xyz="{axis}"/>\n'
    if limit:
        lo, hi, eff, vel = limit
        s += f'    <limit lower="{lo}" upper="{hi}" effort="{eff}" velocity="{vel}"/>\n'
    return s + "  </joint>\n"


def robot(with_arms: bool) -> str:
    out = ['<?xml version="1.0"?>\n',
           "<!-- Generated by tools/assets/make_urdf.py from the LocoMan model figures; do not edit by hand. -->\n",
           f'<robot name="{"locoman" if with_arms else "go1"}">\n']
    out.append(link("base"))
    out.append(joint("floating_base", "fixed", "base", "trunk", "0 0 0"))
    out.append(link("trunk", TRUNK, [('<box size="0.3762 0.0935 0.114"/>',)]))
    for prefix, front, right in LEGS:
        sx = 1 if front else -1
        sy = -1 if right else 1
        narrow = with_arms and front
        hip_len, hip_y = ("0.01", 0.05) if narrow else ("0.04", 0.08)
        out.append(joint(f"{prefix}_hip_joint", "revolute", "trunk", f"{prefix}_hip",
                         f"{sx * 0.1881} {sy * 0.04675} 0", "1 0 0", (-0.863, 0.863, 23.7, 30.1)))
        out.append(link(f"{prefix}_hip", hip(front, right),
                        [(f'<cylinder length="{hip_len}" radius="0.046"/>', f"0 {sy * hip_y} 0", f"{PI_2} 0 0")]))
        rotors = [] if with_arms else [('<cylinder length="0.02" radius="0.035"/>',)]
        out.append(joint(f"{prefix}_hip_rotor_joint", "fixed", "trunk", f"{prefix}_hip_rotor",
                         f"{sx * 0.11215} {sy * 0.04675} 0"))
        out.append(link(f"{prefix}_hip_rotor", ROTOR_X, [(s[0], "0 0 0", f"0 {PI_2} 0") for s in rotors]))
        out.append(joint(f"{prefix}_thigh_joint", "revolute", f"{prefix}_hip", f"{prefix}_thigh",
                         f"0 {sy * 0.08} 0", "0 1 0", (-0.686, 4.501, 23.7, 30.1)))
        out.append(link(f"{prefix}_thigh", thigh(right),
                        [('<box size="0.213 0.0245 0.034"/>', "0 0 -0.1065", f"0 {PI_2} 0")]))
        out.append(joint(f"{prefix}_thigh_rotor_joint", "fixed", f"{prefix}_hip", f"{prefix}_thigh_rotor",
                         f"0.0 {-sy * 0.00015} 0"))
        out.append(link(f"{prefix}_thigh_rotor", ROTOR_Y, [(s[0], "0 0 0", f"{PI_2} 0 0") for s in rotors]))
        out.append(joint(f"{prefix}_calf_joint", "revolute", f"{prefix}_thigh", f"{prefix}_calf",
                         "0 0 -0.213", "0 1 0", (-2.818, -0.888, 35.55, 20.06)))
        out.append(link(f"{prefix}_calf", CALF,
                        [('<box size="0.213 0.016 0.016"/>', "0 0 -0.1065", f"0 {PI_2} 0")]))
        out.append(joint(f"{prefix}_calf_rotor_joint", "fixed", f"{prefix}_thigh", f"{prefix}_calf_rotor",
                         f"0.0 {-sy * 0.03235} 0"))
        out.append(link(f"{prefix}_calf_rotor", ROTOR_Y, [(s[0], "0 0 0", f"{PI_2} 0 0") for s in rotors]))
        out.append(joint(f"{prefix}_foot_fixed", "fixed", f"{prefix}_calf", f"{prefix}_foot", "0 0 -0.213",
                         extra=' dont_collapse="true"'))
        out.append(link(f"{prefix}_foot", FOOT, [('<sphere radius="0.02"/>',)]))
        if with_arms and front:
            arm = ARM[prefix]
            j2 = (-2.4, 0.6) if right else (-0.6, 2.4)
            out.append(joint(f"{prefix}_joint_fixed", "fixed", f"{prefix}_calf", f"{prefix}_link_1",
                             f"0.017662 {sy * 0.033} -0.182"))
            out.append(link(f"{prefix}_link_1", arm["link_1"],
                            [('<box size="0.02 0.03 0.02"/>', f"0 {-sy * 0.015} 0")]))
            out.append(joint(f"{prefix}_joint_1", "revolute", f"{prefix}_link_1", f"{prefix}_link_2",
                             "0 0 0", "0 1 0", (-3.19, 1.74, 1, 1)))
            out.append(link(f"{prefix}_link_2", arm["link_2"],
                            [('<cylinder length="0.0531" radius="0.012"/>', "0 0 -0.02655")]))
            out.append(joint(f"{prefix}_joint_2", "revolute", f"{prefix}_link_2", f"{prefix}_link_3",
                             "0 0 -0.0531", "1 0 0", (*j2, 1, 1)))
            out.append(link(f"{prefix}_link_3", arm["link_3"],
                            [('<box size="0.02 0.02 0.086"/>', "0.006 0 -0.043")]))
            out.append(joint(f"{prefix}_joint_3", "revolute", f"{prefix}_link_3", f"{prefix}_eef",
                             "0 0 -0.086", "0 0 1", (-3.15, 3.15, 1, 1)))
            out.append(link(f"{prefix}_eef", arm["eef"],
                            [('<box size="0.03 0.02 0.045"/>', "0 0 0.0225")]))
    out.append("</robot>\n")
    return "".join(out)


def main() -> None:
    root = Path(__file__).resolve().parents[2]
    for name, arms in (("locoman", True), ("go1", False)):
        path = root / "assets" / "urdf" / f"{name}.urdf"
        path.write_text(robot(arms))
        print(f"wrote {path.relative_to(root)}")


if __name__ == "__main__":
    main()
