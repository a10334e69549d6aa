"""The free cylinder that reach, push and pick-place (and their -wall variants) share (docs/metaworld.md §2.1-2.3): its MJCF and observation."""

from envs import scene
from envs.sawyer import SawyerEnv

# Free cylinder (r 2 cm, half-height 2 cm, 0.75 kg). `objGeom` (a cylinder) touches the table through a
# plane-cylinder pair. MJX has no box-cylinder collision, and a box-mesh (prism) pair costs 4x a whole
# contact-free step, so the fingers touch `objSide`, a capsule of the same radius whose straight part is
# exactly the cylinder's side: side contacts are exact, a finger pressing on the top meets the cap 2 cm
# above the flat top.
# The scene keeps Meta-World's elliptic friction cone and condim 4 (torsional friction; Meta-World's puck,
# pads and claws have condim 4): under the pyramidal cone of the other families the noisy expert's grasp
# squeezed the puck ~5 mm deeper per finger and carried it off where Meta-World's slips out (RESULTS §13). Together
# with the capsule-box fix of envs/collision.py the noisy expert then matches Meta-World step for step.
CYLINDER_ASSETS = ""
_CONTACT = scene.object_contact("1 0.1 0.002")  # both cylinder geoms: friction 1/0.1/0.002


def cylinder_body(mass: float, diaginertia: float) -> str:
    """MJCF of the free cylinder `obj` (joint `objjoint`) at Meta-World's MJCF pose (0, 0.6, 0.02).

    Args:
      mass: kg (reach/push/pick-place: 0.75; pick-out-of-hole: 0.01).
      diaginertia: its principal moments, all equal, kg m^2 (pick-out-of-hole's 1e5 keeps it upright).
    """
    return f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="{mass:g}" diaginertia="{diaginertia:g} {diaginertia:g} {diaginertia:g}"/>
      <geom name="objGeom" type="cylinder" size="0.02 0.02" rgba="1 0 0 1" {_CONTACT}/>
      <geom name="objSide" type="capsule" size="0.02 0.02" rgba="1 0 0 0" {_CONTACT}/>
    </body>
"""


CYLINDER_BODY = cylinder_body(0.75, 8.80012e-04)
CYLINDER_PAIRS = (("table_top", "objGeom"),) + scene.finger_pairs("objSide")


# reach-wall's distractor: a flatter cylinder (r 3 cm, half-height 1.5 cm), same mass and inertia. Under
# the scripted policy only the table touches it in Meta-World (measured), so it has no finger geom.
FLAT_CYLINDER_BODY = f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.75" diaginertia="8.80012e-04 8.80012e-04 8.80012e-04"/>
      <geom name="objGeom" type="cylinder" size="0.03 0.015" rgba="1 0 0 1" {_CONTACT}/>
    </body>
"""
FLAT_CYLINDER_PAIRS = (("table_top", "objGeom"),)


class CylinderEnv(SawyerEnv):
    """Scene and observed object of the cylinder tasks: the `obj` body origin and objGeom's scipy quat.

    `extra_bodies` (MJCF) adds static bodies (push-wall's wall), `extra_pairs` their contact pairs;
    `cylinder_body` / `cylinder_pairs` pick the cylinder (reach-wall's is FLAT_CYLINDER_BODY).
    """

    min_object_goal_xy = 0.15  # Meta-World redraws while the object and goal are within 15 cm (xy)
    extra_bodies = ""
    cylinder_body = CYLINDER_BODY
    cylinder_pairs = CYLINDER_PAIRS
    extra_pairs: tuple[tuple[str, str], ...] = ()

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=self.cylinder_body + self.extra_bodies,
                               pairs=self.cylinder_pairs + self.extra_pairs,
                               assets=CYLINDER_ASSETS, cone="elliptic", condim=4)

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "obj", "objGeom")
