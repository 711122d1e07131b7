"""Gymnasium registration that matches the id (issue 16): ``safetymap/UrbanNav-v0`` is
registered by ``import safetymap`` (the id's namespace), and still by ``import sim`` and
``import urbannav``; each in a fresh process, where nothing else registered it."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, timeout=300, env=None)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout.strip()


def test_make_with_module_prefix_in_a_fresh_process():
    out = _run('''
        import sys, gymnasium
        assert "safetymap/UrbanNav-v0" not in gymnasium.registry
        env = gymnasium.make("safetymap:safetymap/UrbanNav-v0", perception="gt",
                             scene="aces-ramp")
        obs, info = env.reset(seed=0)
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        print(type(env.unwrapped).__module__, env.spec.max_episode_steps, info["cost"] in (0.0, 1.0))
    ''')
    assert out == "urbannav.env 600 True"


@pytest.mark.parametrize("package", ["safetymap", "sim", "urbannav"])
def test_import_registers_without_importing_the_env(package):
    out = _run(f'''
        import sys, gymnasium, {package}
        gymnasium.register_envs({package})
        spec = gymnasium.spec("safetymap/UrbanNav-v0")
        print(spec.entry_point, spec.max_episode_steps, "urbannav.env" in sys.modules)
    ''')
    assert out == "urbannav.env:UrbanNavEnv 600 False"


def test_register_twice_does_not_warn():
    import warnings

    import gymnasium

    from safetygrid.envs import URBANNAV_ID, register_envs

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        register_envs()
        register_envs()
    assert URBANNAV_ID in gymnasium.registry
