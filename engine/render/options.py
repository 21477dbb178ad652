"""How frames are drawn (:class:`RenderOptions`), the views and the OpenGL backends; the package's error."""

from __future__ import annotations

from dataclasses import dataclass

GL_ENV = "MUJOCO_GL"
"""Environment variable that selects MuJoCo's OpenGL backend (egl, osmesa, glfw)."""

DEFAULT_GL = "egl"
BACKENDS = ("egl", "osmesa", "glfw")

VIEWS: dict[str, tuple[float, float]] = {"front": (180.0, -10.0), "side": (100.0, -10.0),
                                         "iso": (145.0, -16.0)}
"""Camera (azimuth, elevation) in degrees per view (MuJoCo's free camera: azimuth 180 looks at the front of
a robot facing +x, 90 at its right side)."""

class RenderError(RuntimeError):
    """Rendering is not possible here (no offscreen OpenGL) or an option is out of range."""



# ---------------------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class RenderOptions:
    """How frames are drawn.

    Attributes:
        width, height: size of one robot's frame (pixels).
        shadows: shadows and floor reflections (about 5x slower a frame on a software renderer).
        samples: multisample anti-aliasing samples of the offscreen buffer (0: none, fastest).
        view: ``auto``, ``front``, ``side`` or ``iso`` (:data:`VIEWS`; ``auto``: :func:`choose_view`).
        margin: the view's height is ``margin`` x the robot's standing height.
        same_scale: frame every robot like the tallest one (their size difference shows) instead of each
            to its own height.
        detail: ``auto``, ``visual`` or ``collision`` (:func:`detail_for`).
        balance: draw each frame's centre-of-mass ground projection (a disc on the floor) and support
            polygon (its outline on the floor) where the played track has them (:func:`play`'s ``balance``).
    """

    width: int = 320
    height: int = 240
    shadows: bool = False
    samples: int = 0
    view: str = "auto"
    margin: float = 1.6
    same_scale: bool = False
    detail: str = "auto"
    balance: bool = False

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise RenderError(f"frame size must be within 16..4096 pixels, got {self.width}x{self.height}")
        if self.samples not in (0, 2, 4, 8):
            raise RenderError(f"samples must be 0, 2, 4 or 8, got {self.samples}")
        if not 1.0 <= self.margin <= 4.0:
            raise RenderError(f"margin must be in [1, 4], got {self.margin}")
        if self.detail not in ("auto", "visual", "collision"):
            raise RenderError(f"detail must be auto, visual or collision, got {self.detail!r}")
        if self.view != "auto" and self.view not in VIEWS:
            raise RenderError(f"view must be auto or one of {', '.join(VIEWS)}, got {self.view!r}")
