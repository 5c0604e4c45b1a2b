"""``bushing_pin.viz`` imports its submodules on first use: the package and the server do not load meshcat."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_the_package_and_the_server_do_not_import_meshcat():
    code = (
        "import sys\n"
        "import bushing_pin.viz as viz\n"
        "assert 'meshcat' not in sys.modules, 'import bushing_pin.viz loaded meshcat'\n"
        "from bushing_pin.viz import MeshcatServer, termination_signals\n"
        "assert 'meshcat' not in sys.modules, 'the server loaded meshcat'\n"
        "from bushing_pin.viz import static_page\n"
        "assert 'meshcat' in sys.modules and 'bushing_pin.viz.player' in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_every_public_name_resolves_to_its_definition():
    import bushing_pin.viz as viz
    from bushing_pin.viz import player, scene, server

    where = {"show_run": player, "static_page": player, "SceneBuilder": scene, "bushing_poses": scene}
    where |= {"MeshcatServer": server, "termination_signals": server}
    assert sorted(where) == sorted(viz.__all__)
    for name, module in where.items():
        assert getattr(viz, name) is getattr(module, name)
        assert name in dir(viz)
    with pytest.raises(AttributeError, match="no_such_name"):
        viz.no_such_name  # noqa: B018
