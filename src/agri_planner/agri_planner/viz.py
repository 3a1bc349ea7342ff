"""Viewer messages of a plan: the field as a MarkerArray, the leader path as nav_msgs/Path.

Imports message types, never rclpy (like agri_common.msg_convert).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from agri_common.field import Field
from agri_common.msg_convert import PATH_STRIDE, path_msg

__all__ = ["PATH_STRIDE", "field_markers", "path_msg"]



def _ring_points(xy: np.ndarray, z: float) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=z) for x, y in xy]


def _circle(cx: float, cy: float, r: float, z: float, n: int = 48) -> list[Point]:
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return _ring_points(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]), z)


def field_markers(fld: Field, frame_id: str = "map") -> MarkerArray:
    """Boundary (green line), obstacles (brown cylinders, R0) and keep-outs (red rings)."""
    out = MarkerArray()
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    out.markers.append(clear)
    boundary = Marker(ns="field", id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    boundary.header.frame_id = frame_id
    boundary.scale.x = 0.5
    boundary.color.g, boundary.color.a = 0.6, 1.0
    boundary.pose.orientation.w = 1.0
    boundary.points = _ring_points(np.asarray(fld.boundary.exterior.coords), 0.0)
    out.markers.append(boundary)
    for i, ob in enumerate(fld.obstacles):
        cyl = Marker(ns="obstacles", id=i, type=Marker.CYLINDER, action=Marker.ADD, text=ob.name)
        cyl.header.frame_id = frame_id
        cyl.pose.position.x, cyl.pose.position.y, cyl.pose.position.z = ob.center_m[0], ob.center_m[1], 2.5
        cyl.pose.orientation.w = 1.0
        cyl.scale.x = cyl.scale.y = 2.0 * ob.radius_m
        cyl.scale.z = 5.0
        cyl.color.r, cyl.color.g, cyl.color.b, cyl.color.a = 0.55, 0.35, 0.17, 0.9
        ring = Marker(ns="keepouts", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        ring.header.frame_id = frame_id
        ring.pose.orientation.w = 1.0
        ring.scale.x = 0.2
        ring.color.r, ring.color.a = 0.9, 1.0
        ring.points = _circle(ob.center_m[0], ob.center_m[1], fld.keepout_radius_m(ob), 0.1)
        out.markers.extend([cyl, ring])
    return out
