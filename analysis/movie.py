"""A movie of a run's frames: the disks to scale in the periodic cell, frame by frame.

    python3 analysis/movie.py RUN.h5 --out FILE.mp4|FILE.gif [--color species|vx] [--every K]
                              [--fps F] [--width PX] [--t-max T] [--overwrite]

RUN.h5 is a chute result with frames (``framesEvery`` > 0, ``/frames``). Each picture shows
every grain to scale (small grey, large orange; or coloured by v_x in sqrt(g d_s) with ``--color
vx``), the disks that cross the periodic edge drawn whole on both sides, the bed (black), the
time (t0), the slope and the mixture; the flow goes to the right. An .mp4 is encoded by ffmpeg
(H.264); without ffmpeg, or for a .gif, Pillow writes a GIF (the .mp4 asked for is then written
as FILE.gif, said on stderr). ``--every K`` keeps one frame in K, ``--t-max`` stops at that
time (t0), ``--width`` is the picture's width in pixels, ``--y-max`` its top (d_s; by default
just above the settled layer, so the first pictures of a loose deposit are cut). A progress
bar goes to stderr.

Refused in one line, exit 2, before any drawing: a file that is no readable chute result, a
result without frames, an output of another kind, an existing output without ``--overwrite``.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from lib.run import h5schema, inputs  # noqa: E402
from lib.run.frames import periodic_images  # noqa: E402

EXIT_REFUSED = 2
SMALL, LARGE, BED = "0.72", "tab:orange", "0.1"


def refuse(message):
    print(f"movie.py: {message}", file=sys.stderr, flush=True)
    sys.exit(EXIT_REFUSED)


def progress(done, total, out=sys.stderr, width=30):
    """A progress bar on one line of ``out``: '[#####.....] 12/40 frames', redrawn at each
    percent (and at the end)."""
    if total and done < total and int(100 * done / total) == int(100 * (done - 1) / total):
        return
    k = int(round(width * done / total)) if total else width
    out.write(f"\rmovie: [{'#' * k}{'.' * (width - k)}] {done}/{total} frames")
    if done >= total:
        out.write("\n")
    out.flush()


def disks(ax, x, y, r, length, colors, z=1):
    """Draw disks at (x, y) of radii r (d_s), each crossing an edge of the period ``length``
    (d_s) drawn whole on both sides; ``colors`` one colour or one per disk ((N,) names or (N, 4)
    RGBA). Returns the collection."""
    idx, xs = periodic_images(x, r, length)
    face = colors if isinstance(colors, str) else np.asarray(colors)[idx]
    col = EllipseCollection(2 * r[idx], 2 * r[idx], np.zeros(len(idx)), units="xy",
                            offsets=np.column_stack([xs, np.asarray(y)[idx]]),
                            offset_transform=ax.transData, facecolors=face, edgecolors="k",
                            linewidths=0.15, zorder=z)
    ax.add_collection(col)
    return col


def default_top(frames):
    """Top of the picture (d_s): 1 d_s above the highest grain once the first tenth of the
    frames is past (a random deposit, looser than the flow, settles first; its first pictures
    are cut there)."""
    top = frames.pos[:, :, 1] + frames.radius.astype(float)
    return float(np.nanmax(top[frames.n_frames // 10:])) + 1.0


class Renderer:
    """Draws the frames of one run (:class:`lib.run.frames.Frames`, root attributes ``attrs``) into
    RGB arrays of one size."""

    def __init__(self, frames, attrs, color="species", width=960, y_max=None):
        self.fr, self.attrs, self.color = frames, attrs, color
        length = frames.length
        r = frames.radius.astype(float)
        top = default_top(frames) if y_max is None else float(y_max)
        self.r, self.length = r, length
        dpi, header = 100, 50                                  # pixels above the cell
        ax_w = 0.98 * width
        ax_h = ax_w * (top + 1.6) / length                    # equal scales in x and y
        fig_h = ax_h + header + 4
        self.fig = plt.figure(figsize=(width / dpi, fig_h / dpi), dpi=dpi)
        self.ax = self.fig.add_axes([0.01, 4 / fig_h, 0.98, ax_h / fig_h])
        ax = self.ax
        ax.set_xlim(0, length)
        ax.set_ylim(-1.6, top)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.plot([0, 0], [-1.6, top], color="0.5", lw=0.6, ls=":")
        ax.plot([length, length], [-1.6, top], color="0.5", lw=0.6, ls=":")
        disks(ax, frames.bed_x, np.full(len(frames.bed_x), -0.5), frames.bed_d / 2, length, BED)
        if color == "vx":
            vx = frames.vel[:, :, 0]
            self.norm = matplotlib.colors.Normalize(0.0, float(np.nanpercentile(vx, 99.5)))
            self.cmap = plt.get_cmap("viridis")
            sm = matplotlib.cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
            cax = self.fig.add_axes([0.74, 1 - 36 / fig_h, 0.24, 9 / fig_h])
            self.fig.colorbar(sm, cax=cax, orientation="horizontal")
            cax.tick_params(labelsize=7)
            cax.set_title(r"$v_x/\sqrt{g d_s}$", fontsize=8)
        else:
            self.species = np.where(frames.large, LARGE, SMALL)
        theta, dr, sr = (attrs.get(k) for k in ("theta", "Dr", "Sr"))
        mixture = "quasi-monodisperse" if sr == 0 else f"$D_r$ = {dr:g}, $S_r$ = {sr:g}"
        self.title = rf"$\theta$ = {theta:g}°   {mixture}   flow $\rightarrow$"
        self.clock = self.fig.text(0.01, 1 - 8 / fig_h, "", va="top",
                                   fontsize=min(9.0, max(5.5, width / 75)))
        self.grains = None

    def frame(self, k):
        """(H, W, 3) uint8 picture of frame ``k``."""
        fr = self.fr
        if self.grains is not None:
            self.grains.remove()
        if self.color == "vx":
            colors = self.cmap(self.norm(fr.vel[k, :, 0]))
        else:
            colors = self.species
        self.grains = disks(self.ax, fr.pos[k, :, 0], fr.pos[k, :, 1], self.r, self.length,
                            colors, z=2)
        self.clock.set_text(f"t = {fr.t[k]:5.1f} $t_0$   {self.title}")
        self.fig.canvas.draw()
        rgb = np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3]
        h, w = rgb.shape[:2]
        return np.ascontiguousarray(rgb[: h - h % 2, : w - w % 2])     # even sizes for H.264


def write_mp4(pictures, n, path, fps):
    """Encode ``n`` pictures (an iterator of (H, W, 3) uint8) into ``path`` with ffmpeg."""
    first = next(pictures)
    h, w = first.shape[:2]
    cmd = ["ffmpeg", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
           "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
           "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "28", "-movflags", "+faststart",
           "-f", "mp4", path]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)
    try:
        proc.stdin.write(first.tobytes())
        progress(1, n)
        for i, pic in enumerate(pictures, start=2):
            proc.stdin.write(pic.tobytes())
            progress(i, n)
    finally:
        proc.stdin.close()
    if proc.wait() != 0:
        raise RuntimeError(f"ffmpeg failed (exit {proc.returncode})")


def write_gif(pictures, n, path, fps, colors=64):
    """Write ``n`` pictures into the GIF ``path`` with Pillow: ``colors`` per picture's palette,
    not dithered (flat disks; dithering only adds noise that compresses badly)."""
    from PIL import Image
    frames = []
    for i, pic in enumerate(pictures, start=1):
        frames.append(Image.fromarray(pic).quantize(colors=colors, method=Image.Quantize.MEDIANCUT,
                                                    dither=Image.Dither.NONE))
        progress(i, n)
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(round(1000 / fps)), loop=0, optimize=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="chute result with frames (.h5)")
    ap.add_argument("--out", required=True, help="FILE.mp4 or FILE.gif")
    ap.add_argument("--color", choices=("species", "vx"), default="species")
    ap.add_argument("--every", type=int, default=1, help="keep one frame in EVERY")
    ap.add_argument("--fps", type=float, default=20.0)
    ap.add_argument("--width", type=int, default=960, help="picture width, pixels")
    ap.add_argument("--t-max", type=float, default=None, help="last time drawn, t0")
    ap.add_argument("--y-max", type=float, default=None,
                    help="top of the picture, d_s (default: above the settled layer)")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    a = ap.parse_args(argv)
    ext = os.path.splitext(a.out)[1].lower()
    if ext not in (".mp4", ".gif"):
        refuse(f"--out {a.out}: give a .mp4 or .gif file")
    for name, value, low in (("--every", a.every, 1), ("--fps", a.fps, 1), ("--width", a.width, 64)):
        if value < low:
            refuse(f"{name} {value:g} must be at least {low}")
    if os.path.exists(a.out) and not a.overwrite:
        refuse(f"--out {a.out} exists; pass --overwrite to replace it")
    try:
        attrs = inputs.read_run(a.run).attrs
    except inputs.BadInput as err:
        refuse(str(err))
    if not h5schema.has_frames(a.run):
        refuse(f"{a.run}: this result holds no frames (run it with framesEvery > 0, in t0)")
    frames = h5schema.read_frames(a.run, every=a.every)
    keep = np.arange(frames.n_frames) if a.t_max is None else np.flatnonzero(frames.t <= a.t_max)
    if not len(keep):
        refuse(f"--t-max {a.t_max:g}: no frame that early (the first is at t={frames.t[0]:g} t0)")
    out = a.out
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        out = os.path.splitext(a.out)[0] + ".gif"
        print(f"movie.py: ffmpeg not found: writing a GIF {out} instead", file=sys.stderr)
        if os.path.exists(out) and not a.overwrite:
            refuse(f"{out} exists; pass --overwrite to replace it")
    renderer = Renderer(frames, attrs, a.color, a.width, a.y_max)
    pictures = (renderer.frame(k) for k in keep)
    folder = os.path.dirname(os.path.abspath(out))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(out)[1], dir=folder)
    os.close(fd)
    try:
        if out.lower().endswith(".mp4"):
            write_mp4(pictures, len(keep), tmp, a.fps)
        else:
            write_gif(pictures, len(keep), tmp, a.fps, colors=12 if a.color == "species" else 48)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print(f"wrote {out} ({len(keep)} frames, t = {frames.t[keep[0]]:.4g} to "
          f"{frames.t[keep[-1]]:.4g} t0, {os.path.getsize(out) / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
