"""Scenes with ground truth: the synthetic road renderer (:mod:`.road`, made of the pieces in
:mod:`.world` and, on request, :mod:`.clutter`), moving sequences (:mod:`.sequence`) and the
Tsukuba images (:mod:`.tsukuba`).

The renderer's entry points are importable from here::

    from trinocular.sim.scenes import SceneSpec, render_scene
"""

from .road import Scene, SceneSpec, render_scene, write_scene

__all__ = ["Scene", "SceneSpec", "render_scene", "write_scene"]
