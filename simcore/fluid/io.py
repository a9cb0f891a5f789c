"""Output of a computed air field: VTK rectilinear grid (.vtr, ParaView), a PNG of the
speed with streamlines, and the same drawing onto a caller's matplotlib axes (a device
picture's air under its particles); matplotlib is imported only by write_png."""

from __future__ import annotations

import os

import numpy as np

from simcore.errors import SimcoreInputError
from simcore.io.files import save_figure, write_atomic


def _atomic_write(path: str, data: bytes) -> None:
    write_atomic(path, data, what="air field output")


def cell_fields(solver) -> dict:
    """Name -> array (nx, ny, nz[, 3]) of what a snapshot shows."""
    d = solver.domain
    out = {"velocity": solver.cell_velocity(), "pressure": solver.pressure(),
           "kind": d.kind[d.inner].astype(float), "void_fraction": solver.eps[d.inner]}
    if solver.turbulence is not None:
        out["nu_t"] = solver.turbulence.nu_t[d.inner]
        out["k"] = solver.turbulence.k[d.inner]
    return out


def write_vtr(solver, path, axes=(0, 1, 2)) -> str:
    """The field as a VTK XML rectilinear grid, one value per cell (ASCII). ``axes``:
    the solver axis that becomes each axis of the file (a device whose frame differs
    from the solver's, e.g. (0, 2, 1) swaps y and z, coordinates and vectors alike)."""
    path = os.fspath(path)
    d = solver.domain
    axes = tuple(int(a) for a in axes)
    if sorted(axes) != [0, 1, 2]:
        raise SimcoreInputError(f"vtr axes {axes!r} must be a permutation of (0, 1, 2)")
    nx, ny, nz = (d.shape[a] for a in axes)
    coords = [d.lo[a] + np.arange(d.shape[a] + 1) * d.h[a] for a in axes]
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="RectilinearGrid" version="0.1" byte_order="LittleEndian">',
             f'<RectilinearGrid WholeExtent="0 {nx} 0 {ny} 0 {nz}">',
             f'<Piece Extent="0 {nx} 0 {ny} 0 {nz}">', '<CellData Scalars="pressure" Vectors="velocity">']
    for name, arr in cell_fields(solver).items():
        comp = 3 if arr.ndim == 4 else 1
        arr = np.transpose(arr, axes + ((3,) if comp == 3 else ()))
        if comp == 3:
            arr = arr[..., list(axes)]
        # VTK orders cells x fastest
        flat = np.transpose(arr, (2, 1, 0, 3) if comp == 3 else (2, 1, 0)).reshape(-1)
        lines.append(f'<DataArray type="Float64" Name="{name}" NumberOfComponents="{comp}" format="ascii">')
        lines.append(" ".join(f"{v:.9g}" for v in flat))
        lines.append("</DataArray>")
    lines.append("</CellData><Coordinates>")
    for a, c in enumerate(coords):
        lines.append(f'<DataArray type="Float64" Name="{"xyz"[a]}" format="ascii">')
        lines.append(" ".join(f"{v:.9g}" for v in c))
        lines.append("</DataArray>")
    lines += ["</Coordinates></Piece></RectilinearGrid></VTKFile>", ""]
    _atomic_write(path, "\n".join(lines).encode())
    return path


def draw_speed_streamlines(ax, xa, xb, ua, ub, cmap: str = "viridis", streamlines: bool = True,
                           density: float = 1.2, line_colour: str = "white", colorbar: bool = True,
                           label: str = "air speed (m/s)"):
    """Draw a plane of air onto a matplotlib axes: the speed |(ua, ub)| as colour and
    its streamlines. ``xa`` (na,) and ``xb`` (nb,) are evenly spaced coordinates (any
    unit: the caller's axes), ``ua`` and ``ub`` the in-plane components, shape (nb, na)
    (row = xb). Returns the colour mesh (for a colour bar of the caller's own)."""
    xa, xb = np.asarray(xa, dtype=float), np.asarray(xb, dtype=float)
    ua, ub = np.asarray(ua, dtype=float), np.asarray(ub, dtype=float)
    if ua.shape != (xb.size, xa.size) or ub.shape != ua.shape:
        raise SimcoreInputError(f"air plane: components of shape {ua.shape} and {ub.shape} do not match the "
                                f"{xb.size} x {xa.size} points")
    speed = np.hypot(ua, ub)
    im = ax.pcolormesh(xa, xb, speed, shading="nearest", cmap=cmap)
    if streamlines and speed.max() > 0 and xa.size > 1 and xb.size > 1:
        # no streamlines through still air (below 1 % of the peak speed): they would only
        # show the direction of round-off
        still = speed < 0.01 * speed.max()
        ax.streamplot(xa, xb, np.ma.masked_where(still, ua), np.ma.masked_where(still, ub), color=line_colour,
                      linewidth=0.6, density=density, arrowsize=0.6)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=label)
    return im


def plane_of(solver, plane: str = "xy", index: int | None = None):
    """(xa, xb, ua, ub) of a plane of cells of a solved field (``xy``, ``xz`` or
    ``yz``; ``index`` of the cell layer across it, default the middle): the cell
    centres (m) and the in-plane velocity components (m/s), shape (nb, na)."""
    if plane not in ("xy", "xz", "yz"):
        raise SimcoreInputError(f"plane {plane!r} must be xy, xz or yz")
    d = solver.domain
    a, b = "xyz".index(plane[0]), "xyz".index(plane[1])
    c = 3 - a - b
    k = d.shape[c] // 2 if index is None else int(index)
    if not 0 <= k < d.shape[c]:
        raise SimcoreInputError(f"plane index {index} is outside 0..{d.shape[c] - 1}")
    sl: list[slice | int] = [slice(None)] * 3
    sl[c] = k
    v = solver.cell_velocity()[tuple(sl)]
    if a > b:
        v = np.swapaxes(v, 0, 1)
    xa = d.lo[a] + (np.arange(d.shape[a]) + 0.5) * d.h[a]
    xb = d.lo[b] + (np.arange(d.shape[b]) + 0.5) * d.h[b]
    return xa, xb, v[..., a].T, v[..., b].T


def draw_field(ax, solver, plane: str = "xy", index: int | None = None, scale: float = 1.0, **kw):
    """Speed and streamlines of a plane of a solved field onto ``ax`` (coordinates times
    ``scale``, e.g. 1e3 for mm); keywords go to :func:`draw_speed_streamlines`."""
    xa, xb, ua, ub = plane_of(solver, plane, index)
    return draw_speed_streamlines(ax, xa * scale, xb * scale, ua, ub, **kw)


def write_png(solver, path, plane: str = "xy", index: int | None = None, title: str | None = None,
              particles=None) -> str:
    """Speed (colour) and streamlines in a plane of cells (``xy``, ``xz`` or ``yz``;
    ``index`` of the cell layer across it, default the middle); optional particle
    positions (k, 3) drawn as dots."""
    xa, xb, ua, ub = plane_of(solver, plane, index)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = os.fspath(path)
    d = solver.domain
    a, b = "xyz".index(plane[0]), "xyz".index(plane[1])
    fig, ax = plt.subplots(figsize=(7, 7 * (xb[-1] - xb[0] + d.h[b]) / (xa[-1] - xa[0] + d.h[a]) + 0.6), dpi=110)
    draw_speed_streamlines(ax, xa, xb, ua, ub)
    if particles is not None and len(particles):
        p = np.asarray(particles, dtype=float).reshape(-1, 3)
        ax.plot(p[:, a], p[:, b], ".", ms=2, color="orange")
    ax.set_xlabel(f"{plane[0]} (m)")
    ax.set_ylabel(f"{plane[1]} (m)")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    return save_figure(fig, path, what="air picture")
