"""Names and render groups of a built world's geoms (shared by the builder, the ray-cast camera and the oracle).

Geom groups (what the ray-cast camera sees, `joinjax.scene.depth`): 0 floor, table, room,
wheelchair and user; 1 objects; 2 the anchor arm; 4 the complement; 5 the complement's head
(``COMPLEMENT_HEAD_GEOMS``: the camera sits inside them, so they are never rendered).
"""

__all__ = [
    "ANCHOR_PREFIX",
    "COMPLEMENT_PREFIX",
    "GROUP_ENVIRONMENT",
    "GROUP_OBJECTS",
    "GROUP_ANCHOR",
    "GROUP_COMPLEMENT",
    "GROUP_COMPLEMENT_HEAD",
    "COMPLEMENT_HEAD_GEOMS",
    "ANCHOR_HAND_GEOMS",
    "ANCHOR_MOUNT_GEOMS",
]

ANCHOR_PREFIX = "anchor/"
COMPLEMENT_PREFIX = "complement/"
GROUP_ENVIRONMENT = 0
GROUP_OBJECTS = 1
GROUP_ANCHOR = 2
GROUP_COMPLEMENT = 4
GROUP_COMPLEMENT_HEAD = 5
#: complement geoms the head camera sits in (never rendered)
COMPLEMENT_HEAD_GEOMS = ("col_head", "col_head_pan", "col_head_tilt")
#: anchor geoms allowed to touch the object the anchor holds
ANCHOR_HAND_GEOMS = ("col_gripper", "col_bracelet_link", "col_spherical_wrist_2_link")
#: anchor geoms fixed at the mount (not checked against the wheelchair and its user)
ANCHOR_MOUNT_GEOMS = ("col_base_link", "col_shoulder_link")
