"""The writers of an animation: the frames of a :class:`~coopgvf.outputs.animation.scene.Scene`
encoded as a GIF (Pillow) or an MP4 (H.264 by the ffmpeg of ``imageio-ffmpeg``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.animation import AbstractMovieWriter, FFMpegWriter
from numpy.typing import NDArray

from coopgvf.outputs.animation.frames import AnimationError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.outputs.animation.scene import Scene

__all__ = ["GifWriter", "Mp4Writer"]


def _palette(rgb: NDArray[np.uint8], exact: int = 24) -> NDArray[np.float64]:
    """255 palette colours ``(255, 3)`` for the image ``rgb (h, w, 3)``: median cut, with the
    ``exact`` most frequent colours (background, panes, grid, text) kept exactly."""
    from PIL import Image

    image = Image.fromarray(rgb, mode="RGB")
    quantized = image.quantize(255, method=Image.Quantize.MEDIANCUT)
    entries = np.array(quantized.getpalette()[: 3 * 255], dtype=float).reshape(-1, 3)
    entries = np.vstack([entries, np.zeros((255 - len(entries), 3))])
    common = sorted(image.getcolors(image.width * image.height) or [], reverse=True)
    taken: list[int] = []
    for _, color in common[:exact]:
        dist = np.sum((entries - np.asarray(color[:3], dtype=float)) ** 2, axis=1)
        dist[taken] = np.inf
        j = int(np.argmin(dist))
        entries[j] = color[:3]
        taken.append(j)
    return entries


class _Quantizer:
    """Maps RGB pixels to the index of their nearest palette entry (no dithering, so a pixel
    that does not change keeps its index from frame to frame), remembering the colours seen:
    the frames of a figure share a few hundred colours, each looked up once."""

    _UNKNOWN = 0xFFFF

    def __init__(self, entries: NDArray[np.float64]):
        self.entries = entries
        self._table = np.full(1 << 24, self._UNKNOWN, dtype=np.uint16)

    def __call__(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        key = rgb[..., 0].astype(np.uint32) << 16
        key |= rgb[..., 1].astype(np.uint32) << 8
        key |= rgb[..., 2]
        index = self._table[key]
        unknown = index == self._UNKNOWN
        if unknown.any():
            colors = np.unique(key[unknown])
            parts = np.stack([colors >> 16, (colors >> 8) & 255, colors & 255], axis=1)
            dist = np.sum((parts[:, None, :].astype(float) - self.entries[None]) ** 2, axis=2)
            self._table[colors] = np.argmin(dist, axis=1)
            index = self._table[key]
        return index.astype(np.uint8)


class GifWriter(AbstractMovieWriter):
    """Frames from :meth:`Scene.render` as palette images, saved by Pillow as one looping
    GIF (the format is given explicitly, so the file name needs no ``.gif`` suffix).

    Every frame is mapped onto one palette (made from a frame in the middle of the run,
    without dithering), so the pixels that stay still keep their values from frame to frame
    and Pillow stores each frame as the changed pixels of the rectangle that changed.
    """

    def __init__(self, scene: Scene, fps: float):
        super().__init__(fps=fps)
        self._scene = scene
        self._frames: list[NDArray[np.uint8]] = []
        self._entries: NDArray[np.float64] | None = None
        self._quantizer: _Quantizer | None = None

    def _rgb(self) -> NDArray[np.uint8]:
        width, height = self._scene.pixel_size
        rgba = np.frombuffer(self._scene.render(), dtype=np.uint8)
        return rgba.reshape(height, width, 4)[..., :3]

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._frames = []
        scene = self._scene
        scene.update(len(scene.indices) // 2)
        self._entries = _palette(self._rgb())
        self._quantizer = _Quantizer(self._entries)

    def grab_frame(self, **savefig_kwargs):
        self._frames.append(self._quantizer(self._rgb()))

    def finish(self):
        from PIL import Image

        palette = self._entries.astype(np.uint8).ravel().tolist()
        frames = self._frames
        height, width = frames[0].shape

        def image(index: NDArray[np.uint8]):
            im = Image.frombytes("P", (width, height), index.tobytes())
            im.putpalette(palette)
            return im

        def rest():  # each frame handed over once, not kept twice
            frames.reverse()
            frames.pop()
            while frames:
                yield image(frames.pop())

        self._quantizer = None
        image(frames[0]).save(self.outfile, format="GIF", save_all=True, append_images=rest(),
                              duration=round(1000 / self.fps), loop=0, optimize=True)
        self._frames = []


class Mp4Writer(FFMpegWriter):
    """ffmpeg through a pipe, fed with the frames of :meth:`Scene.render`."""

    def __init__(self, scene: Scene, fps: float):
        # "-f mp4": the temporary file name has no .mp4 suffix for ffmpeg to go by
        super().__init__(fps=fps, codec="h264",
                         extra_args=["-pix_fmt", "yuv420p", "-movflags", "+faststart",
                                     "-f", "mp4"])
        self._scene = scene

    def grab_frame(self, **savefig_kwargs):
        frame = self._scene.render()
        if self._scene.pixel_size != tuple(self.frame_size):
            raise AnimationError(
                f"frame of {self._scene.pixel_size} pixels, expected {tuple(self.frame_size)}"
            )
        self._proc.stdin.write(frame)
