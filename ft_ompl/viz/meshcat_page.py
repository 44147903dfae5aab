"""The page around a meshcat scene: a recording window (`RecordingWindow`) that keeps the
commands a server would send, what the page says about the scene (`SceneInfo`), and the
self-contained offline page's template and viewer JavaScript. `ft_ompl.viz.meshcat_scene`
builds the scene and writes or serves it.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from ft_ompl.viz.meshcat_base import hex_color

__all__ = ["RecordingWindow", "SceneInfo", "page_html"]


@dataclass
class SceneInfo:
    """What `ft_ompl.viz.meshcat_scene.build_scene` drew, for the page around it: legend
    entries (colour, label), text lines, sizes."""

    title: str
    legend: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    frames: int = 0
    fps: int = 30
    workspace_scale: float = 1.0
    meshes: str | None = None
    camera: tuple | None = None  # (eye, target, (box lo, box hi)), world frame, scene units

# --- the recording window (serverless HTML) ---------------------------------------------------------


class RecordingWindow:
    """A meshcat window that keeps the scene instead of sending it: `meshcat.Visualizer(window=
    RecordingWindow())`. It mirrors the server's scene tree (later commands replace earlier ones
    for the same object, transform or animation), so `commands()` is what a server would send to
    a new browser, in the same order, with the animation last."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.count = 0

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        self.count += 1
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        if kind == "set_animation":
            self.animation = packed
            return
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)

    def commands(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    # The Visualizer API calls these on live windows only.
    def open(self):  # pragma: no cover - nothing to open
        return self

    def close(self) -> None:  # pragma: no cover
        pass


# --- outputs --------------------------------------------------------------------------------------------


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #ft-legend {{ position: absolute; left: 6px; top: 6px; max-width: 44vw; padding: 4px 8px;
    font: 11px/1.3 sans-serif; color: #222; background: rgba(255, 255, 255, 0.8); border-radius: 4px; }}
  #ft-legend summary {{ font-weight: bold; font-size: 12px; cursor: pointer; }}
  #ft-legend .key {{ display: inline-block; margin-right: 10px; white-space: nowrap; }}
  #ft-legend .sw {{ display: inline-block; width: 9px; height: 9px; margin-right: 4px;
    vertical-align: -1px; border-radius: 2px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{legend}
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [{commands}];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
</body>
</html>
"""


def _legend_html(info: SceneInfo, show: bool = True) -> str:
    if not show:
        return ""
    rows = [html.escape(line) for line in info.lines]
    keys, seen = [], set()
    for color, label in info.legend:
        if label not in seen:
            seen.add(label)
            keys.append(f'<span class="key"><span class="sw" style="background:{hex_color(color)}"></span>'
                        f'{html.escape(label)}</span>')
    return (f'<details id="ft-legend" open><summary>{html.escape(info.title)}</summary>'
            + "<br>".join(rows) + "<br>" + "".join(keys) + "</details>")


def _viewer_js() -> str:
    from meshcat.servers.zmqserver import VIEWER_ROOT

    js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    return js.replace("</script", "<\\/script")


def page_html(window: RecordingWindow, info: SceneInfo, legend: bool = True) -> str:
    """The self-contained page replaying the commands `window` recorded, with the scene's legend."""
    commands = ",".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in window.commands())
    return _PAGE.format(title=html.escape(f"ft-ompl view: {info.title}"), legend=_legend_html(info, legend),
                        viewer_js=_viewer_js(), commands=commands)
