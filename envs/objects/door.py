"""The safe and its hinged door that door-open and door-close share (docs/metaworld.md §2.4): MJCF, task vector, observation."""

from envs.sawyer import SawyerEnv, scipy_quat_from_matrix

# The safe (`door`) is a fixture placed per task (its `body_pos`); its frame is visual (the hand stays in
# front of it). The fingers touch the handle: the post (along y) and the two coaxial grip cylinders
# (along x), as capsules of the same radius and straight length (MJX has no box-cylinder collision).
# The door panel (touched in door-close) and the handle base stay out of the fingers' reach behind the grip. Site `handle` is
# the centre and frame of Meta-World's visual handle mesh (the observed point).
DOOR_BODIES = """
    <body name="door" pos="0 0.9 0.15">
      <geom name="door_frame_side" type="box" pos="-0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1"
            contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
      <geom type="box" pos="0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 0.138" size="0.188 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 -0.138" size="0.189 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0.094 0" size="0.188 0.012 0.126" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <body name="door_link" pos="-0.185 -0.1 0">
        <inertial pos="0.223702 -0.020428 0" quat="0.555446 0.555434 0.437591 0.437592" mass="2.22982"
                  diaginertia="0.043618 0.037338 0.01169"/>
        <joint name="doorjoint" type="hinge" axis="0 0 1" range="-2 0" damping="2" armature="0.001"/>
        <geom name="door_panel" type="box" pos="0.185 0 0" size="0.18 0.01 0.123" rgba="0.3 0.32 0.35 1" contype="0"
              conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom type="cylinder" pos="0.325 -0.006 0" quat="0.707388 0.706825 0 0" size="0.028 0.012"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <geom name="handle_post" type="capsule" pos="0.325 -0.065 0" quat="0.707388 0.706825 0 0" size="0.013 0.047"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom name="handle_grip" type="capsule" pos="0.381 -0.12 0" quat="0.707388 0 0.706825 0" size="0.019 0.075"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom name="handle_knob" type="capsule" pos="0.395 -0.12 0" quat="0.707388 0 0.706825 0" size="0.023 0.054"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <site name="handle" pos="0.37572163 -0.107139895 0.0000359487" quat="0.15117109 0.6907585 -0.15062097 0.69087866"
              size="0.005"/>
      </body>
    </body>
"""


class DoorEnv(SawyerEnv):
    """The door's task vector (the safe's position) and observed point (site `handle`, its frame's scipy quat)."""

    rand_low = (0.0, 0.85, 0.15)
    rand_high = (0.1, 0.95, 0.15)

    def object_pose(self, data):
        site = self.mj_model.site("handle").id
        return data.site_xpos[site], scipy_quat_from_matrix(data.site_xmat[site].reshape(3, 3))
