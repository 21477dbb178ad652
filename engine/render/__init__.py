"""Render motions of the teacher and student robots side by side: frames, a contact sheet and an animation.

A **track** is one motion of one robot, played either through the project's simulator (:mod:`engine.sim`:
the same servo targets, lead-in, segments and warm starts as the stability check, so a fall shows as a
fall and its time is the simulator's ``time_to_fall_s``) or kinematically (joint angles set directly, the
base held at the home pose). Every track is played over the same episode, ``motion + settle_s``, and its
poses are taken at the sample times the caller asks for.

Frames are rendered offscreen by MuJoCo (``MUJOCO_GL``: ``egl`` unless the user chose another backend) with
shadows, reflections and textures off by default (4-5x faster a frame than with them on the software
renderer): a light floor with a grid (its spacing a round fraction of the robot's height), a sky gradient
behind (composited where the depth buffer is empty) and each row's robot tinted by its role (teacher blue,
ideal green, converted orange; plain motions keep the model's colours). Each robot is framed to its own
size (the camera's distance from its standing height; ``same_scale`` frames every robot like the tallest,
so their size difference shows); the camera follows the base horizontally so that a fall stays in view.
On request (``RenderOptions.balance``, with ``play(..., balance=True)``) every frame also shows the centre of
mass's ground projection (a magenta disc) and, simulated, the support polygon of the feet on the floor (a
navy outline), from the simulator's balance sensors (:mod:`engine.balance`) in the played state, drawn
through the robot where it hides them; the contact sheet's legend says so. The view is
``front``, ``side`` or ``iso``; ``auto`` (the default) takes the side view when the motion moves
mostly forward or backward (a kick, a step: toward a front camera), else ``iso``.

Outputs (:func:`contact_sheet`, :func:`animation_frames`) are Pillow images; the same tracks and options
give the same pixels (and :func:`write_gif` / PNG saving the same bytes). A robot whose visual meshes are
too heavy for a software renderer (OP3: 929 166 triangles) is drawn with its collision shapes unless
``detail = "visual"`` (:func:`detail_for`).

The package: :mod:`engine.render.options` (:class:`RenderOptions`), :mod:`engine.render.play` (tracks and
their poses), :mod:`engine.render.scene` (the offscreen drawing) and :mod:`engine.render.images` (pictures
and files); everything public is importable from ``engine.render``.
"""

from engine.render.images import (
    COM_LEGEND,
    FALL_RGB,
    NO_MOTION,
    SUPPORT_LEGEND,
    TEXT_RGB,
    animation_frames,
    contact_sheet,
    fall_index,
    legend_height,
    mp4_writer,
    row_title,
    title_height,
    write_gif,
    write_mp4,
    write_png,
)
from engine.render.options import BACKENDS, DEFAULT_GL, GL_ENV, VIEWS, RenderError, RenderOptions
from engine.render.play import (
    MOVE_TOL_RAD,
    Played,
    Track,
    episode_duration_s,
    first_fall_s,
    play,
    sample_times,
    track_moves,
)
from engine.render.scene import (
    COM_RGBA,
    MAX_VISUAL_FACES,
    ROLE_RGB,
    SUPPORT_RGBA,
    FrameRenderer,
    Renderer,
    choose_view,
    detail_for,
    gl_backend,
    grid_spacing_m,
    leg_extent_m,
    role_colours,
    standing_height_m,
    visual_faces,
)

__all__ = [
    "BACKENDS", "COM_LEGEND", "COM_RGBA", "DEFAULT_GL", "FALL_RGB", "GL_ENV", "MAX_VISUAL_FACES",
    "MOVE_TOL_RAD", "NO_MOTION", "ROLE_RGB", "SUPPORT_LEGEND", "SUPPORT_RGBA", "TEXT_RGB", "VIEWS",
    "FrameRenderer", "Played",
    "RenderError", "RenderOptions", "Renderer", "Track",
    "animation_frames", "choose_view", "contact_sheet", "detail_for", "episode_duration_s", "fall_index",
    "first_fall_s", "gl_backend", "grid_spacing_m", "leg_extent_m", "legend_height", "mp4_writer", "play",
    "role_colours", "row_title", "sample_times", "standing_height_m", "title_height", "track_moves",
    "visual_faces", "write_gif", "write_mp4", "write_png",
]
