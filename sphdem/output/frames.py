"""HDF5 frames plus XDMF indexes that ParaView and meshio open directly.

Each frame is its own file ``frames/frame_NNNNNN.h5``, written under a temporary name and
renamed when complete, and the indexes are rewritten the same way after each frame: a run
killed at any moment leaves every earlier frame, and an index of them, readable. The index
``frames.xdmf`` holds every block of every frame (ParaView's multiblock time series); each
block also has its own ``frames_<block>.xdmf`` in the layout ``meshio.xdmf.TimeSeriesReader``
reads. Times are written exactly (shortest round-trip decimal), so a reader gets each frame's
own time back. A frame holds one HDF5 group per block (``fluid``, ``walls``, ``dem``, ...), each
with ``position`` (n, 3) and any per-particle fields (n,) or (n, 3).
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

FRAME_RE = re.compile(r"frame_(\d{6})\.h5$")


class FrameWriter:
    """Writes frames into ``out_dir/frames`` and keeps ``out_dir/frames.xdmf`` current."""

    def __init__(self, out_dir: str | Path, resume_time: float | None = None):
        self.out_dir = Path(out_dir)
        self.frame_dir = self.out_dir / "frames"
        self.frame_dir.mkdir(parents=True, exist_ok=True)
        self.index: list[tuple[float, str, dict]] = []
        if resume_time is not None:
            self._reload(resume_time)

    def _reload(self, resume_time: float) -> None:
        """Keep frames up to the checkpoint time; later ones will be written again."""
        for path in sorted(self.frame_dir.glob("frame_*.h5")):
            try:
                with h5py.File(path, "r") as f:
                    t = float(f.attrs["time"])
                    layout = _layout(f)
            except (OSError, KeyError):
                path.unlink()  # an unfinished file from the interrupted run
                continue
            if t <= resume_time * (1 + 1e-12):
                self.index.append((t, path.name, layout))
            else:
                path.unlink()
        self._write_index()

    @property
    def count(self) -> int:
        return len(self.index)

    def write(self, time: float, step: int, blocks: dict[str, dict[str, np.ndarray]],
              attrs: dict | None = None) -> Path:
        """Write one frame at simulated ``time`` (s) and update the index."""
        name = f"frame_{len(self.index):06d}.h5"
        final = self.frame_dir / name
        tmp = final.with_suffix(".h5.tmp")
        with h5py.File(tmp, "w") as f:
            f.attrs["time"] = time
            f.attrs["step"] = step
            for k, v in (attrs or {}).items():
                f.attrs[k] = v
            for block, fields in blocks.items():
                g = f.create_group(block)
                for field, arr in fields.items():
                    g.create_dataset(field, data=np.ascontiguousarray(arr))
            layout = _layout(f)
        os.replace(tmp, final)
        self.index.append((time, name, layout))
        self._write_index()
        return final

    def _write_index(self) -> None:
        """frames.xdmf (every block of every frame, for ParaView) and one frames_<block>.xdmf per
        block (that block's time series, for meshio)."""
        lines = ['<Grid Name="frames" GridType="Collection" CollectionType="Temporal">']
        for time, name, layout in self.index:
            lines.append(f'  <Grid Name="{name[:-3]}" GridType="Collection" CollectionType="Spatial">')
            lines.append(f'    <Time Value="{float(time)!r}"/>')
            for block, fields in layout.items():
                if _count(fields):
                    lines += _block_grid(name, block, fields, topology=True, indent="    ")
            lines.append("  </Grid>")
        _write_xdmf(self.out_dir / "frames.xdmf", lines + ["</Grid>"])
        for block in dict.fromkeys(b for _, _, layout in self.index for b, fields in layout.items() if _count(fields)):
            lines = [f'<Grid Name={quoteattr(block)} GridType="Collection" CollectionType="Temporal">']
            for time, name, layout in self.index:
                if _count(layout.get(block, {})):
                    lines += _block_grid(name, block, layout[block], topology=False, indent="  ", time=time)
            _write_xdmf(self.out_dir / f"frames_{block}.xdmf", lines + ["</Grid>"])


def _count(fields: dict) -> int:
    return fields["position"][0][0] if "position" in fields else 0


def _block_grid(frame: str, block: str, fields: dict, topology: bool, indent: str, time=None) -> list[str]:
    """One block of one frame as an XDMF Uniform grid of points.

    ParaView's index gives the points a Polyvertex topology; meshio's time-series reader takes
    no topology without a connectivity array, so its grids have none, carry their own time,
    and repeat the positions as a ``position`` attribute: that reader reads the geometry of
    the first frame only, and the attributes of every frame."""
    name = quoteattr(block if topology else frame[:-3])
    lines = [f'<Grid Name={name} GridType="Uniform">']
    if time is not None:
        lines.append(f'  <Time Value="{float(time)!r}"/>')
    if topology:
        lines.append(f'  <Topology TopologyType="Polyvertex" NumberOfElements="{_count(fields)}" NodesPerElement="1"/>')
    lines += ['  <Geometry GeometryType="XYZ">', "    " + _item(frame, block, "position", fields["position"]),
              "  </Geometry>"]
    for field, meta in fields.items():
        if field == "position" and topology:
            continue
        shape = meta[0]
        kind = "Vector" if len(shape) == 2 and shape[1] == 3 else "Scalar"
        if len(shape) > 1 and kind == "Scalar":
            kind = "Matrix"
        lines.append(f'  <Attribute Name={quoteattr(field)} AttributeType="{kind}" Center="Node">')
        lines.append("    " + _item(frame, block, field, meta))
        lines.append("  </Attribute>")
    return [indent + ln for ln in lines + ["</Grid>"]]


def _write_xdmf(path: Path, grids: list[str]) -> None:
    """An XDMF file holding ``grids`` in its one Domain, written under a temporary name first."""
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>", *grids, "</Domain>", "</Xdmf>", ""]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)


def _layout(f: h5py.File) -> dict:
    return {b: {k: (f[b][k].shape, f[b][k].dtype) for k in f[b]} for b in f if isinstance(f[b], h5py.Group)}


def _item(frame: str, block: str, field: str, meta) -> str:
    shape, dtype = meta
    number = "Float" if np.issubdtype(dtype, np.floating) else ("UInt" if np.issubdtype(dtype, np.unsignedinteger) else "Int")
    dims = " ".join(str(d) for d in shape)
    return (f'<DataItem Dimensions="{dims}" NumberType="{number}" Precision="{np.dtype(dtype).itemsize}" '
            f'Format="HDF">frames/{frame}:/{block}/{field}</DataItem>')


def read_frame(path: str | Path) -> tuple[dict, dict[str, dict[str, np.ndarray]]]:
    """(attributes, blocks) of one frame file, for analysis and tests."""
    with h5py.File(path, "r") as f:
        attrs = dict(f.attrs)
        blocks = {b: {k: f[b][k][()] for k in f[b]} for b in f}
    return attrs, blocks
