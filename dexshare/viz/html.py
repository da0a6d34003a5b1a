"""Self-contained static pages of a meshcat scene (three.js and the meshcat viewer inlined, no server needed).

meshcat's own ``static_html`` replays each command through an asynchronous ``fetch`` of a ``data:`` URL, with the
animation (kept on the scene root) first. The page here decodes the same packed commands synchronously, in order,
with the animation last, so the first frame drawn is the final scene and the animation's timeline is in the
viewer's "Animations" panel.
"""

from __future__ import annotations

import base64
import functools
import html
import json
from collections.abc import Sequence
from pathlib import Path

from dexshare.errors import MissingDependencyError
from dexshare.extras import require


@functools.lru_cache(maxsize=1)
def meshcat_viewer_js() -> str:
    """The meshcat viewer bundle (three.js included) shipped with the meshcat package."""
    meshcat = require("meshcat", extra="viz")
    path = Path(str(meshcat.__file__)).parent / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise MissingDependencyError("meshcat viewer", f"{path} is missing; reinstall meshcat==0.3.2")
    return path.read_text(encoding="utf-8")


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; background: #2b2f36; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #dexshare-caption {{ position: absolute; left: 10px; bottom: 8px; font: 13px sans-serif; color: #9aa0a8;
                       pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="dexshare-caption">{caption}</div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
  document.body.setAttribute("data-dexshare-commands", String(commands.length));
}})();
</script>
</body>
</html>
"""


def static_html(commands: Sequence[bytes], *, title: str = "dexshare", caption: str = "") -> str:
    """A self-contained HTML page that replays packed meshcat ``commands`` in order.

    Args:
        commands: msgpack-packed meshcat commands (:meth:`SceneSink.scene_commands`).
        title: the page title.
        caption: one line of text drawn at the bottom left (muted grey).

    """
    encoded = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    return _PAGE.format(
        title=html.escape(title),
        caption=html.escape(caption),
        viewer_js=meshcat_viewer_js(),
        commands=encoded,
    )
