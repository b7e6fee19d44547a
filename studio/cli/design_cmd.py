"""``python -m studio design check|new`` (a design file said in words, or a commented
template) and ``python -m studio export`` (a layout as .glb or the studio's layout JSON)."""

from __future__ import annotations

from pathlib import Path

from studio.cli.args import design_of
from studio.errors import StudioError


def cmd_design(args):
    from studio.design.describe import TEMPLATE, check_report
    from studio.design.design import load_design, parse_design

    if args.design_command == "check":
        return check_report(load_design(args.file))
    path = Path(args.file)
    if path.exists() and not args.force:
        raise StudioError(f"{args.file!r} exists; expected a new file name (or --force to "
                          "replace it)")
    parse_design(TEMPLATE, source="template")          # the template is itself valid
    path.write_text(TEMPLATE, encoding="utf-8")
    return ({"written": str(path)},
            f"wrote {path}; edit it, then: python -m studio design check {path}")


def cmd_export(args):
    """`export`: the layout as .glb (``studio.design.export_glb``) or the layout JSON."""
    from studio.design.export_glb import FRAME, layout_glb, panel_pose
    from studio.design.space import LayoutSpace
    from studio.store.saved import saved_cells

    design = design_of(args)
    cells = LayoutSpace(design).parse(saved_cells([args.layout], design)[0])
    out = Path(args.out)
    if out.suffix.lower() == ".glb":
        data = layout_glb(cells, design, args.name)
        kind = "glTF 2.0 binary"
    else:
        from studio.app.sessions import export_text
        from studio.design.geometry import Layout
        data = export_text(Layout.of(cells, design.canvas), design, args.name).encode("utf-8")
        kind = "layout JSON"
    try:
        out.write_bytes(data)
    except OSError as exc:
        raise StudioError(f"--out {args.out!r} cannot be written ({exc.strerror}); expected a "
                          "writable file") from None
    pose = panel_pose(cells, design)
    c = pose.canvas_centre
    lines = [f"wrote {out} ({kind}, {len(data):,} bytes): layout {','.join(map(str, cells))} "
             f"of design {design.name!r}"]
    if kind.startswith("glTF"):
        lines.append(f"frame: {FRAME}")
        lines.append(f"  canvas {pose.width:.3f} x {pose.height:.3f} m, centre ({c[0]:+.3f}, "
                     f"{c[1]:+.3f}, {c[2]:+.3f}) m, tilt {design.canvas.tilt:g} deg")
        lines += [f"  {b.name} (cell {b.cell}, {b.size:.3f} m): ({b.position[0]:+.3f}, "
                  f"{b.position[1]:+.3f}, {b.position[2]:+.3f}) m" for b in pose.buttons]
    payload = {"out": str(out), "format": "glb" if kind.startswith("glTF") else "json",
               "bytes": len(data), "layout": list(cells), "design": design.ident(),
               "frame": FRAME, "canvas": {"width_m": pose.width, "height_m": pose.height,
                                          "centre_m": list(c), "tilt_deg": design.canvas.tilt},
               "buttons": [{"name": b.name, "cell": b.cell, "size_m": b.size,
                            "position_m": list(b.position)} for b in pose.buttons]}
    return payload, "\n".join(lines)
