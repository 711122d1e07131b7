"""Field declarations shared by several primitives."""

from __future__ import annotations

from dataclasses import field

from scenes.primitives.base import MATERIALS, spec_field


def material_field():
    return spec_field(None, kind="choice", choices=MATERIALS, nullable=True,
                      doc="surface material (default per type)")


def name_field():
    return spec_field(None, kind="str", nullable=True,
                      doc="traceable name (default '<type>_<index>')")


def yaw_field():
    return spec_field(0.0, ge=-360.0, le=360.0, doc="heading of the local x axis, degrees")


def base_field():
    return spec_field(None, nullable=True, doc="z of the bottom (m); default floor height")


def hazard_field():
    """The optional ``hazard`` section (:class:`scenes.hazards.Hazard`): which hazard
    class and instance the object belongs to; left out of saved files when unset."""
    return field(default=None, metadata=dict(kind="dc:Hazard", nullable=True, omit_none=True,
                                             doc="hazard class and instance (scenes.hazards)"))
