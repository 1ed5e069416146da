"""The one scene description every renderer draws the vehicles with: the top-down frame
(:mod:`tandemlift.render`), the 3-D frame (:mod:`tandemlift.render3d`) and the replay page
(:mod:`tandemlift.view.page`, which hands it to ``web/src/bodies.js``, ``plots.js`` and the
page's key in its JSON, so the page's script holds no copy).

Each vehicle's arm length is the World's: a live frame's ``render_state`` and a run folder's
``scene.json`` carry it (``BaselineRun.scene``, as :func:`arm_lengths` reads it); a run folder
without ``scene.json`` is drawn with the default vehicles' (the core's, the hummingbird's of
``env/src/params.rs``). The rotor discs' radius and the colours are the drawing's own.
"""

from __future__ import annotations

from tandemlift import _core

#: The default vehicles (the core's, ``_core.default_scene()``): what a run folder without
#: ``scene.json`` is drawn with.
DEFAULT_SCENE: dict = _core.default_scene()
#: The default vehicle's arm [m].
ARM_LENGTH: float = DEFAULT_SCENE["arm_length"]["leader"]
#: Drawn rotor radius [m] (the hummingbird's 8-inch propellers).
ROTOR_RADIUS = 0.1
#: Each agent's colour, by role: its body, rotors, force arrow and tension curve.
AGENT_COLOURS = {"leader": "#f08c14", "follower": "#1ea03c"}


def rgb(colour: str) -> tuple[int, int, int]:
    """A ``#rrggbb`` colour as an (r, g, b) triple of 0-255 ints."""
    return (int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16))


def arm_lengths(scene: dict | None) -> dict[str, float]:
    """Each role's arm length [m] from a scene (``BaselineRun.scene``, ``render_state()["scene"]``,
    a checked ``scene.json``), the default vehicles' where it names none."""
    arms = {**DEFAULT_SCENE["arm_length"], **(scene or {}).get("arm_length", {})}
    return {role: float(arms[role]) for role in AGENT_COLOURS}


def description() -> dict[str, object]:
    """The scene as the replay page's JSON holds it: geometry [m] and colours by role."""
    return {
        "arm_length": ARM_LENGTH,
        "rotor_radius": ROTOR_RADIUS,
        "colours": dict(AGENT_COLOURS),
    }
