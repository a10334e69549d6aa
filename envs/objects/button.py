"""The spring-loaded button in its box that button-press and button-press-topdown share (docs/metaworld.md §2.7, §2.17)."""

BUTTON_START = (0.0, -0.1935, 0.0)  # site `buttonStart` on `box`
HOLE = (0.0, -0.1, 0.0)  # site `hole` on `box`

# The box (`box`) is a fixture placed per task (its `body_pos`); its housing is visual (the hand stays in
# front of it). The fingers touch only the button's cap, a disc (r 4.3 cm, 1.1 cm half-thick along y)
# modelled as a box with the same flat face (MJX has no box-cylinder collision; a capsule would bulge
# 4.3 cm out of the face): exact where the fingers press, near the button's axis. The button is on a
# spring (stiffness 0.5 about q = 0.5) that keeps it pressed against its outer limit.
BUTTON_BODY = """
      <body name="buttonbox">
        <inertial pos="0 0.012 0" quat="0.707107 0 0 0.707107" mass="11.241216" diaginertia="0.112591 0.095289 0.095272"/>
        <geom type="box" pos="0 0.012 0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0.012 -0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="-0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <body name="button">
          <inertial pos="0 -0.1935 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
          <joint name="btnbox_joint" type="slide" axis="0 -1 0" range="-0.06 0" damping="1" stiffness="0.5"
                 springref="0.5"/>
          <geom type="cylinder" pos="0 -0.128 0" quat="0.707388 0.706825 0 0" size="0.021 0.039"
                rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
          <geom name="button_cap" type="box" pos="0 -0.183 0" size="0.043 0.011 0.043" rgba="0.8 0.1 0.1 1"
                contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        </body>
      </body>
"""
