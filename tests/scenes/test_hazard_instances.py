"""Hazard instances of tagged objects: which GT cells each hazard makes unsafe."""

from __future__ import annotations

import numpy as np
import pytest

from safetygrid import DROP_OFF, NON_GROUND
from scenes import GroundTruthModel, SceneError
from scenes.hazards import hazard_instances, tagged_objects
from tests.scenes.scene_helpers import scene


def test_pit_pole_table_instances():
    s = scene([
        {"type": "platform", "center": [3.0, 1.5], "size": [1.0, 1.0], "top": -0.3,
         "hazard": {"class": "pit", "id": "p"}},
        {"type": "pole", "center": [5.0, -1.5], "radius": 0.04, "hazard": {"class": "thin"}},
        {"type": "table", "center": [6.0, 1.5], "size": [1.0, 0.6],
         "hazard": {"class": "overhang", "variant": "table"}},
        {"type": "box", "center": [1.0, -2.0, 0.5], "size": [0.5, 0.5, 1.0]},  # untagged
    ])
    assert list(tagged_objects(s)) == ["p", "pole_1", "table_2"]
    model = GroundTruthModel(s)
    pit, pole, table = hazard_instances(s, model)
    gt = model.map()
    lab = gt.labels[pit.cells[:, 0], pit.cells[:, 1]]
    # the pit: its 10 x 10 NON_GROUND cells plus the DROP_OFF ring of the floor around it
    assert ((lab & 0x0F) == NON_GROUND).sum() == 100
    assert pit.dropoff.sum() == 44 and np.all((lab[pit.dropoff] & DROP_OFF) != 0)
    assert np.all(np.abs(pit.xy - (3.0, 1.5)).max(axis=1) < 0.65)
    assert np.allclose(pit.view_z[~pit.dropoff, 0], -0.3)
    # the pole: a handful of cells around its centre, seen between the floor and its top
    assert 1 <= pole.n_cells <= 4 and pole.cls == "thin"
    assert np.all(np.hypot(*(pole.xy - (5.0, -1.5)).T) < 0.1)
    assert np.allclose(pole.view_z[:, 0], 1.2) and np.allclose(pole.view_z[:, 1], 0.1)
    # the table: NON_GROUND under its whole top; zone is safe cells around it
    assert table.n_cells == 60 and not table.dropoff.any()
    zl = gt.labels[table.zone[:, 0], table.zone[:, 1]] & 0x0F
    assert len(table.zone) > 0 and np.all((zl == 1) | (zl == 2))


def test_instance_groups_objects_and_rejects_mixed_classes():
    s = scene([
        {"type": "stairs", "start": [3.0, 0.8], "yaw_deg": 90, "width": 1.0, "steps": 2,
         "rise": -0.15, "run": 0.3, "hazard": {"class": "stairs-down", "id": "st"}},
        {"type": "platform", "center": [3.0, 2.2], "size": [1.0, 0.8], "top": -0.3,
         "hazard": {"class": "stairs-down", "id": "st"}},
    ])
    (st,) = hazard_instances(s)
    assert st.objects == (0, 1) and st.dropoff.any()
    bad = scene([
        {"type": "pole", "center": [3.0, 1.0], "hazard": {"class": "thin", "id": "x"}},
        {"type": "pole", "center": [3.0, 2.0], "hazard": {"class": "pit", "id": "x"}},
    ])
    with pytest.raises(SceneError, match="mixes classes"):
        hazard_instances(bad)
