"""``sim.camera`` re-exports the camera model that moved to ``safetygrid.camera``
(issue 16): existing ``from sim.camera import ...`` code gets the very same objects."""

import safetygrid.camera as model
import sim.camera as shim


def test_every_public_name_is_the_same_object():
    public = [n for n, v in vars(model).items() if not n.startswith("_")
              and (getattr(v, "__module__", None) == model.__name__ or n.isupper())]
    assert set(public) == set(shim.__all__)
    for name in public:
        assert getattr(shim, name) is getattr(model, name), name
