"""The pictures: contact sheet and animation frames (Pillow images), and the PNG, GIF and MP4 writers."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from PIL import Image, ImageDraw, ImageFont

from engine.render.options import RenderError
from engine.render.play import Played
from engine.render.scene import COM_RGBA, SUPPORT_RGBA, Renderer

FALL_RGB = (200, 30, 30)
TEXT_RGB = (20, 20, 24)


# ---------------------------------------------------------------------------------------------- pictures
def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=size)


def _fitted_font(text: str, width_px: int, size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """The default font at ``size`` pixels, or smaller (down to 9) until ``text`` fits ``width_px``."""
    while size > 9:
        font = _font(size)
        if font.getlength(text) <= width_px:
            return font
        size -= 1
    return _font(9)


def title_height(h: int) -> int:
    """Height (pixels) of the title band above a row or panel of ``h``-pixel frames."""
    return max(22, h // 8)


def _time_text(t_s: float) -> str:
    return f"t = {t_s:.2f} s"


def _fall_text(p: Played) -> str:
    if p.kinematic:
        return "kinematic"
    return "stands" if p.time_to_fall_s is None else f"falls at {p.time_to_fall_s:.2f} s"


NO_MOTION = "no joint moves"
COM_LEGEND = "centre of mass projected on the floor"
SUPPORT_LEGEND = "support polygon (hull of the soles on the floor)"
KINEMATIC_LEGEND = "kinematic: no support polygon (no contact forces)"


def _rgb(rgba: tuple[float, ...]) -> tuple[int, int, int]:
    return (round(255 * rgba[0]), round(255 * rgba[1]), round(255 * rgba[2]))


def _legend(draw: ImageDraw.ImageDraw, y0: int, band_h: int, played: Sequence[Played], font: Any) -> None:
    """The balance marks' legend in the band from row ``y0`` (``band_h`` pixels high): a magenta disc for the
    centre of mass, a navy line for the support polygon (when some row has one), and a note when some row
    is kinematic (it has none)."""
    r = max(4, band_h // 4)
    x, cy = 10, y0 + band_h // 2
    draw.ellipse((x, cy - r, x + 2 * r, cy + r), fill=_rgb(COM_RGBA))
    x += 2 * r + 6
    draw.text((x, cy), COM_LEGEND, fill=TEXT_RGB, font=font, anchor="lm")
    x += int(font.getlength(COM_LEGEND)) + 18
    if any(p.support_xy is not None for p in played):
        draw.line((x, cy, x + 4 * r, cy), fill=_rgb(SUPPORT_RGBA), width=3)
        x += 4 * r + 6
        draw.text((x, cy), SUPPORT_LEGEND, fill=TEXT_RGB, font=font, anchor="lm")
        x += int(font.getlength(SUPPORT_LEGEND)) + 18
    if any(p.kinematic for p in played):
        draw.text((x, cy), KINEMATIC_LEGEND, fill=TEXT_RGB, font=font, anchor="lm")


def legend_height(renderer: Renderer, played: Sequence[Played]) -> int:
    """Height (pixels) of the balance legend under a contact sheet: a title band when the balance marks
    are drawn (``opts.balance`` and some track has them), else 0."""
    drawn = renderer.opts.balance and any(p.com_xy is not None for p in played)
    return title_height(renderer.opts.height) if drawn else 0


def row_title(p: Played) -> str:
    """The text above a track's row: its label and, when simulated, whether and when it falls; a track whose
    joints do not move says so."""
    still = "" if p.moves else f" · {NO_MOTION}"
    return f"{p.track.label}: {_fall_text(p)}{still}"


def fall_index(p: Played) -> int | None:
    """Index of the first sample at or after the track's fall, ``None`` if it does not fall."""
    for i, t in enumerate(p.times_s):
        if p.fallen_at(float(t)):
            return i
    return None


def _badge(draw: ImageDraw.ImageDraw, xy: tuple[int, int], text: str, font: Any, colour: tuple[int, int, int],
           anchor: str = "la") -> None:
    """``text`` on a white box with a border of ``colour`` (readable on any background)."""
    box = draw.textbbox(xy, text, font=font, anchor=anchor)
    pad = 3
    draw.rectangle((box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad), fill=(255, 255, 255),
                   outline=colour, width=2)
    draw.text(xy, text, fill=colour, font=font, anchor=anchor)


def contact_sheet(renderer: Renderer, played: Sequence[Played]) -> Image.Image:
    """One row per track, one column per sample time; each frame labelled with its time, the first frame of
    a fallen robot framed in red and labelled ``fell at``; a track whose joints do not move says so on its
    frames.

    With the balance marks drawn (``opts.balance``) a legend under the rows says what they are.

    The image is ``columns * width`` wide and ``rows * (title + height)`` high (pixels,
    :func:`title_height`), plus :func:`legend_height`."""
    w, h = renderer.opts.width, renderer.opts.height
    n = len(played[0].times_s)
    title_h = title_height(h)
    legend_h = legend_height(renderer, played)
    sheet = Image.new("RGB", (n * w, len(played) * (title_h + h) + legend_h), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    f_time, f_badge = _font(max(11, h // 15)), _font(max(12, h // 11))
    for r, p in enumerate(played):
        y0 = r * (title_h + h)
        fell = fall_index(p)
        text = row_title(p)
        draw.text((6, y0 + 2), text, fill=FALL_RGB if p.time_to_fall_s is not None else TEXT_RGB,
                  font=_fitted_font(text, n * w - 12, title_h - 8))
        for c in range(n):
            x0, y1 = c * w, y0 + title_h
            sheet.paste(Image.fromarray(renderer.frame(p, c)), (x0, y1))
            draw.text((x0 + 5, y1 + 4), _time_text(float(p.times_s[c])), fill=TEXT_RGB, font=f_time)
            if not p.moves:
                _badge(draw, (x0 + w - 10, y1 + h - 10), NO_MOTION, f_badge, TEXT_RGB, anchor="rd")
            if fell is not None and c == fell:
                for k in range(3):
                    draw.rectangle((x0 + k, y1 + k, x0 + w - 1 - k, y1 + h - 1 - k), outline=FALL_RGB)
                _badge(draw, (x0 + 10, y1 + h - 10), f"fell at {p.time_to_fall_s:.2f} s", f_badge, FALL_RGB,
                       anchor="ld")
            if c:
                draw.line((x0, y1, x0, y1 + h - 1), fill=(255, 255, 255))
    if legend_h:
        _legend(draw, len(played) * (title_h + h), legend_h, played, _font(max(11, h // 15)))
    return sheet


def animation_frames(renderer: Renderer, played: Sequence[Played]) -> list[Image.Image]:
    """The tracks side by side at every sample time, each panel titled, with a time stamp; a fallen robot's
    panel says so from its fall on, a still one that no joint moves. Each image is ``len(played) * width``
    x ``title + height`` pixels (:func:`title_height`)."""
    w, h = renderer.opts.width, renderer.opts.height
    title_h = title_height(h)
    f_time, f_badge = _font(max(12, h // 14)), _font(max(12, h // 11))
    fonts = [_fitted_font(p.track.label, w - 12, title_h - 8) for p in played]
    out = []
    for i, t in enumerate(played[0].times_s):
        im = Image.new("RGB", (len(played) * w, title_h + h), (255, 255, 255))
        draw = ImageDraw.Draw(im)
        for c, p in enumerate(played):
            im.paste(Image.fromarray(renderer.frame(p, i)), (c * w, title_h))
            draw.text((c * w + 6, 2), p.track.label, fill=TEXT_RGB, font=fonts[c])
            if c:
                draw.line((c * w, 0, c * w, title_h + h - 1), fill=(255, 255, 255), width=2)
            if not p.moves:
                _badge(draw, (c * w + w - 10, title_h + h - 10), NO_MOTION, f_badge, TEXT_RGB, anchor="rd")
            if p.fallen_at(float(t)):
                _badge(draw, (c * w + 10, title_h + h - 10), f"fell at {p.time_to_fall_s:.2f} s", f_badge,
                       FALL_RGB, anchor="ld")
        draw.text((len(played) * w - 8, title_h + 4), _time_text(float(t)), fill=TEXT_RGB, font=f_time,
                  anchor="ra")
        out.append(im)
    return out


def write_png(image: Image.Image, path: Path) -> Path:
    """Save ``image`` as PNG (no metadata, so equal pixels give equal bytes), atomically."""
    return _atomic(path, lambda tmp: image.save(tmp, format="PNG", optimize=False))


def write_gif(frames: Sequence[Image.Image], path: Path, frame_s: float) -> Path:
    """Save an animated GIF that loops, ``frame_s`` seconds per frame (GIF counts in 10 ms), atomically."""
    ms = max(20, round(frame_s * 100) * 10)
    palette = _shared_palette(frames)
    pal = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    return _atomic(path, lambda tmp: pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:],
                                                 duration=ms, loop=0, optimize=False, disposal=1))


def mp4_writer() -> str | None:
    """The ``ffmpeg`` executable that writes MP4 files, if one is installed (``$PATH``)."""
    import shutil

    return shutil.which("ffmpeg")


def write_mp4(frames: Sequence[Image.Image], path: Path, frame_s: float, ffmpeg: str) -> Path:
    """Save an H.264 MP4 (yuv420p, one encoder thread and ``-bitexact`` so that the same frames give the
    same bytes) through ``ffmpeg``, ``1 / frame_s`` frames per second, atomically."""
    import subprocess

    w, h = frames[0].size
    w2, h2 = w - w % 2, h - h % 2  # yuv420p needs even sizes
    fps = f"{1.0 / frame_s:.6f}"

    def save(tmp: Path) -> None:
        cmd = [ffmpeg, "-nostdin", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w2}x{h2}", "-r", fps, "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p",
               "-threads", "1", "-bitexact", "-map_metadata", "-1", "-fflags", "+bitexact",
               "-flags:v", "+bitexact", "-f", "mp4", str(tmp)]
        data = b"".join(f.crop((0, 0, w2, h2)).tobytes() for f in frames)
        done = subprocess.run(cmd, input=data, capture_output=True, check=False)
        if done.returncode != 0:
            last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
            raise RenderError(f"{path}: ffmpeg could not write the MP4 ({last})")

    return _atomic(path, save)


def _shared_palette(frames: Sequence[Image.Image], samples: int = 8) -> Image.Image:
    """One 255-colour palette for every frame (no colour flicker, and far faster than a median cut per
    frame): the octree palette of up to ``samples`` frames spread over the animation, the last included."""
    idx = sorted({round(k * (len(frames) - 1) / max(1, samples - 1)) for k in range(samples)})
    w, h = frames[0].size
    strip = Image.new("RGB", (w, h * len(idx)))
    for n, i in enumerate(idx):
        strip.paste(frames[i], (0, n * h))
    return strip.quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)


def _atomic(path: Path, save: Any) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    try:
        save(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
