"""The operator dashboard: one HTML page that polls the API (the last frame with its candidates, the pick
history and success rate, camera and robot status) once a second. No external assets: it works in a cell
without internet."""

from __future__ import annotations

import html

__all__ = ["dashboard_html"]

_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>binpick: {recipe}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1em; background: #f6f6f6; color: #222; }}
h1 {{ font-size: 1.3em; }} .row {{ display: flex; gap: 1.5em; flex-wrap: wrap; }}
.card {{ background: #fff; border-radius: 6px; padding: 0.8em; box-shadow: 0 1px 3px #0002; }}
table {{ border-collapse: collapse; font-size: 0.85em; }} td, th {{ padding: 2px 8px; border-bottom: 1px solid #ddd; }}
.ok {{ color: #080; }} .fail {{ color: #b00; }} #overlay {{ max-width: 640px; width: 100%; }}
</style></head>
<body>
<h1>binpick vision service: recipe <b>{recipe}</b></h1>
<div class="row">
 <div class="card"><img id="overlay" alt="last frame with its candidates" data-loaded="0"></div>
 <div class="card">
  <p>success rate: <b id="success">–</b> (<span id="picked">0</span> picked, <span id="failed">0</span> failed)</p>
  <p>looks: <span id="looks">0</span>; last: <span id="last">–</span>; median perception <span id="perc">–</span> ms</p>
  <p>camera: <span id="camera">–</span></p><p>robot: <span id="robot">–</span></p>
  <table id="history"><thead><tr><th>#</th><th>look</th><th>status</th><th>score</th><th>outcome</th>
  <th>reason</th><th>perception ms</th></tr></thead><tbody></tbody></table>
 </div>
</div>
<script>
const q = new URLSearchParams(location.search); const tok = q.get("token");
const opt = tok ? {{headers: {{"Authorization": "Bearer " + tok}}}} : {{}};
const withTok = (u) => tok ? u + (u.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(tok) : u;
let lastLook = -1;
async function j(u) {{ const r = await fetch(u, opt); if (!r.ok) throw new Error(u + " " + r.status); return r.json(); }}
function cell(tr, text, cls) {{ const td = document.createElement("td"); td.textContent = text; if (cls) td.className = cls; tr.appendChild(td); }}
async function refresh() {{
  try {{
    const st = await j("/status"); const v = st.vision;
    document.getElementById("camera").textContent = v.camera + (v.has_cell ? "" : " (uploads only)");
    document.getElementById("robot").textContent = st.robot ? JSON.stringify(st.robot) : "not connected to the service";
    document.getElementById("looks").textContent = v.looks + v.detects;
    document.getElementById("last").textContent = v.last_status || "–";
    const s = await j("/statistics");
    document.getElementById("picked").textContent = s.picked; document.getElementById("failed").textContent = s.failed;
    document.getElementById("success").textContent = s.success_rate == null ? "–" : (100 * s.success_rate).toFixed(1) + " %";
    document.getElementById("perc").textContent = s.perception_ms_median == null ? "–" : s.perception_ms_median;
    if (v.look_id !== lastLook && v.look_id > 0) {{
      lastLook = v.look_id; const img = document.getElementById("overlay");
      img.onload = () => img.dataset.loaded = "1"; img.src = withTok("/snapshot?look=" + v.look_id);
    }}
    const h = await j("/history"); const body = document.querySelector("#history tbody"); body.replaceChildren();
    for (const r of h.cycles) {{
      const tr = document.createElement("tr"); tr.className = "cycle";
      cell(tr, r.id); cell(tr, r.look_id); cell(tr, r.status); cell(tr, r.candidate ? r.candidate.score : "");
      cell(tr, r.outcome || "", r.outcome); cell(tr, r.reason || ""); cell(tr, r.perception_ms == null ? "" : r.perception_ms.toFixed(1));
      body.appendChild(tr);
    }}
    document.body.dataset.refreshed = String(Number(document.body.dataset.refreshed || 0) + 1);
  }} catch (e) {{ document.getElementById("last").textContent = "error: " + e.message; }}
}}
refresh(); setInterval(refresh, 1000);
</script></body></html>
"""


def dashboard_html(recipe: str) -> str:
    return _PAGE.format(recipe=html.escape(recipe))
