"""The rehearsal view's drawing and panels in a real browser (headless
Chromium over the DevTools protocol, as view_browser.py drives it): for each
show given, starts `skyshow run SHOW --view`, opens the page and measures
what Chromium drew. Prints one JSON object per show, on one line each.

    python3 view_layout.py --skyshow BIN SHOW.yaml [SHOW.yaml ...]
        the graph: every edge label's box and every state's box
        (getBoundingClientRect), and the pairs that overlap; then each group
        folded in turn (a click on its name): the folded node, the edges
        that end on it, the overlaps of that drawing; then opened again
    --panels
        also the Vars panel's rows, the catching plane's axes, scale bar and
        hand target, and, after a broken save of SHOW.yaml, the red bar's
        code excerpt rows against the height their font needs (an
        underscore sits below the baseline)

Extra arguments after `--` go to `skyshow run`.
"""
import argparse
import asyncio
import json
import os
import re
import signal
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_browser import Browser, start_skyshow  # noqa: E402

# Boxes of the drawing as Chromium laid them out, in CSS px.
BOXES = r"""JSON.stringify((() => {
  const box = (e) => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; };
  const svg = document.querySelector('#graph svg');
  return {
    engine: svg ? svg.getAttribute('data-engine') : null,
    note: svg ? svg.getAttribute('data-note') : null,
    labels: [...document.querySelectorAll('#graph .edge text')].filter(t => t.textContent.trim())
      .map(t => ({edge: t.closest('.edge').id, text: t.textContent, box: box(t)})),
    states: [...document.querySelectorAll('#graph .state rect')]
      .map(r => ({state: r.closest('.state').id, box: box(r)})),
    edges: [...document.querySelectorAll('#graph .edge')].map(e => [e.dataset.from, e.dataset.to]),
    groups: [...document.querySelectorAll('#graph .group')].map(g => g.dataset.group),
    folded: [...document.querySelectorAll('#graph .state.folded')].map(g => ({group: g.dataset.group, states: g.dataset.states.split(' ')})),
  };
})())"""

# Overlap below this (px, in both directions) is a touch, not an overlap.
SLACK_PX = 0.5


def overlap(a, b):
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w > SLACK_PX and h > SLACK_PX


def overlaps(d):
    out = []
    labels, states = d["labels"], d["states"]
    for i in range(len(labels)):
        for j in range(i + 1, len(labels)):
            if overlap(labels[i]["box"], labels[j]["box"]):
                out.append([labels[i]["edge"] + " " + labels[i]["text"], labels[j]["edge"] + " " + labels[j]["text"]])
        for s in states:
            if overlap(labels[i]["box"], s["box"]):
                out.append([labels[i]["edge"] + " " + labels[i]["text"], s["state"]])
    return out


async def boxes(browser):
    return json.loads(await browser.js(BOXES))


async def drawing(browser):
    d = await boxes(browser)
    return {
        "engine": d["engine"], "note": d["note"], "labels": len(d["labels"]), "states": len(d["states"]),
        "edges": len(d["edges"]), "groups": d["groups"], "overlaps": overlaps(d),
        "label_sizes_ok": all(l["box"][2] > l["box"][0] and l["box"][3] > l["box"][1] for l in d["labels"]),
    }, d


async def fold_each(browser, open_drawing):
    """Folds each group (a click on its name), reads the drawing, opens it
    again (a click on the folded node)."""
    out = []
    all_states = {s["state"][len("state-"):] for s in open_drawing["states"]}
    for g in open_drawing["groups"]:
        sel = f"#graph .group[data-group='{g}'] .fold"
        clicked = await browser.js(f"(() => {{ const t = document.querySelector(\"{sel}\"); if (!t) return false; t.dispatchEvent(new MouseEvent('click', {{bubbles: true}})); return true; }})()")
        shown = await browser.wait_for(f"!!document.querySelector(\"#graph .state.folded[data-group='{g}']\")", 15)
        r = {"group": g, "clicked": clicked, "folded_shown": bool(shown)}
        if shown:
            summary, d = await drawing(browser)
            members = next(f["states"] for f in d["folded"] if f["group"] == g)
            # Every edge of the open drawing with one end inside the group
            # and one outside is drawn (to or from the folded node); the
            # ones with both ends inside go.
            crossing = [e for e in open_drawing["edges"] if (e[0] in members) != (e[1] in members)]
            inside = [e for e in open_drawing["edges"] if e[0] in members and e[1] in members]
            r.update({
                "members": members,
                "members_hidden": not any(("state-" + m) in {s["state"] for s in d["states"]} for m in members),
                "crossing_kept": sorted(map(tuple, crossing)) == sorted(tuple(e) for e in d["edges"] if (e[0] in members) != (e[1] in members)),
                "inside_gone": not any(e[0] in members and e[1] in members for e in d["edges"]),
                "inside_before": len(inside),
                "others_kept": sorted(s for s in all_states if s not in members) == sorted(s["state"][len("state-"):] for s in d["states"] if s["state"].startswith("state-")),
                "overlaps": summary["overlaps"],
                "engine": summary["engine"],
            })
            await browser.js(f"document.querySelector(\"#graph .state.folded[data-group='{g}']\").dispatchEvent(new MouseEvent('click', {{bubbles: true}}))")
            r["opened_again"] = bool(await browser.wait_for(
                f"!document.querySelector('#graph .state.folded') && !!document.querySelector(\"#graph .group[data-group='{g}']\")", 15))
        out.append(r)
    return out


# The catching plane as drawn: what app.js says it drew where, and the
# canvas's pixels there.
PLANE = r"""JSON.stringify((() => {
  const c = document.getElementById('plane'), g = c.getContext('2d'), p = window.skyshow.plane;
  if (!p) return null;
  const px = (x, y) => Array.from(g.getImageData(Math.round(x), Math.round(y), 1, 1).data);
  return {
    drawn: p,
    axis_x_pixel: px(p.origin_px[0], p.origin_px[1] - 40),
    axis_y_pixel: px(p.origin_px[0] - 40, p.origin_px[1]),
    bar_pixel: px((p.bar_px[0] + p.bar_px[2]) / 2, p.bar_px[1]),
    text: document.getElementById('catch-text').textContent,
  };
})())"""

VARS = r"""JSON.stringify([...document.querySelectorAll('#vars tbody tr')].map(tr => [...tr.cells].map(td => td.textContent)))"""

# Each line of the red bar's excerpts against the room its monospace font
# needs: the font's ascent and descent, and how far an underscore reaches
# below the baseline.
EXCERPT = r"""JSON.stringify((() => {
  const rows = [...document.querySelectorAll('#diagnostics pre .row')];
  if (!rows.length) return null;
  const cs = getComputedStyle(rows[0]);
  const g = document.createElement('canvas').getContext('2d');
  g.font = cs.fontSize + ' ' + cs.fontFamily;
  const m = g.measureText('_');
  const lines = rows.map(r => { const b = r.getBoundingClientRect(); return {top: b.top, height: b.height, text: r.textContent}; });
  const pre = rows[0].parentElement;
  return {
    font_size_px: parseFloat(cs.fontSize), line_height: cs.lineHeight,
    font_ascent_px: m.fontBoundingBoxAscent, font_descent_px: m.fontBoundingBoxDescent,
    underscore_descent_px: m.actualBoundingBoxDescent,
    lines: lines, pre_clipped: pre.scrollHeight > pre.clientHeight + 1,
  };
})())"""


async def panels(browser, url, show):
    out = {}
    out["vars"] = json.loads(await browser.wait_for(
        "document.querySelectorAll('#vars tbody tr td.value').length ? " + VARS + " : ''", 20) or "[]")
    # The hand target's coordinates show when the show aims the hand
    # (a catch); the axes and the bar are there from the first tick.
    out["hand_target_text"] = await browser.wait_for(
        "(() => { const t = document.getElementById('catch-text').textContent; return /hand target \\(-?[0-9.]+, -?[0-9.]+, -?[0-9.]+\\) m/.test(t) ? t : ''; })()", 60)
    plane = await browser.js(PLANE)
    out["plane"] = json.loads(plane) if plane else None
    with open(show) as f:
        good = f.read()
    lines = good.splitlines(keepends=True)
    i = next(k for k, l in enumerate(lines) if re.search(r"\bto: wait\b", l))
    lines[i] = lines[i].replace("to: wait", "to: wait_for_the_next_ball", 1)
    with open(show + ".tmp", "w") as f:
        f.write("".join(lines))
    os.replace(show + ".tmp", show)
    shown = await browser.wait_for("document.getElementById('disk').className === 'broken' && document.querySelectorAll('#diagnostics pre .row').length", 20)
    excerpt = await browser.js(EXCERPT) if shown else None
    out["excerpt"] = json.loads(excerpt) if excerpt else None
    with open(show + ".tmp", "w") as f:
        f.write(good)
    os.replace(show + ".tmp", show)
    out["cleared"] = bool(await browser.wait_for("document.getElementById('disk').className === 'ok'", 20))
    return out


async def one(browser, binary, show, extra, want_panels):
    proc, url, lines = start_skyshow(binary, show, extra)
    out = {"show": os.path.basename(show)}
    try:
        await browser.call("Page.navigate", url=url)
        out["loaded"] = bool(await browser.wait_for(
            "window.skyshow && window.skyshow.connected && !!window.skyshow.tick && !!document.querySelector('#graph svg[data-engine]')", 60))
        if out["loaded"]:
            summary, d = await drawing(browser)
            out.update(summary)
            out["graph_note"] = await browser.js("document.getElementById('graph-note').textContent")
            out["folds"] = await fold_each(browser, d)
            if want_panels:
                out.update(await panels(browser, url, show))
    finally:
        # Off the page before the run ends: its reconnecting to a run that
        # has gone is not an error of the next show's page.
        try:
            await browser.call("Page.navigate", url="about:blank")
            await asyncio.sleep(0.3)
        except Exception:
            pass
        out["errors"] = list(browser.errors)
        browser.errors.clear()
        proc.send_signal(signal.SIGINT)
        try:
            rest, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rest, _ = proc.communicate()
        out["skyshow_exit"] = proc.returncode
        out["skyshow_panicked"] = "panicked" in "".join(lines) + (rest or "")
    return out


async def main(a, extra):
    browser = Browser()
    try:
        await browser.open()
        await browser.call("Emulation.setDeviceMetricsOverride", width=1400, height=1700, deviceScaleFactor=1, mobile=False)
        for show in a.shows:
            r = await one(browser, a.skyshow, show, extra, a.panels)
            print(json.dumps(r), flush=True)
    finally:
        browser.close()


if __name__ == "__main__":
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    p = argparse.ArgumentParser()
    p.add_argument("--skyshow", required=True)
    p.add_argument("--panels", action="store_true")
    p.add_argument("shows", nargs="+")
    asyncio.run(main(p.parse_args(argv), extra))
