"""The operator page's charts, as drawn: do they follow their data, and does the data show?

    import charts
    problems = charts.check(b, "run at 70 s", window=(10.0, 70.0))   # a recorded run's window
    problems = charts.check(b, "live", history_s=60.0, last_t=t)     # the live page

Read from the page through dygraphs' own API (xAxisRange, yAxisRange, getArea, toDomCoords,
numRows/getValue: the rows each chart was last given), not from what the page prints. For every
chart, of the rows inside its x range and its visible series:
  - x: a recorded run's chart shows exactly the slider's window, filled with data to within a
    sample at each end; the live chart spans exactly its data, the last history_s at most, and
    ends at the newest point (last_t);
  - y: the range contains the data's min and max, and the data fill at least half of it (a
    range that follows the data, not a fixed or a stale one);
  - the points of that min and max show: inside the plot area, and the chart's canvas is what is
    on top there (no legend or other element drawn over them).
check() returns the problems as strings (empty: all good); summary() gives the ranges.
"""
import json

# A sample is 0.04 s (Table 1's 25 Hz); 0.1 s is "to within a sample" with room.
SAMPLE_SLACK_S = 0.1

_JS = r"""(() => {
  const out = [];
  for (const c of charts) {
    const g = c.g, div = c.div;
    const [x0, x1] = g.xAxisRange(), [y0, y1] = g.yAxisRange(), area = g.getArea();
    const labels = g.getLabels(), vis = g.visibility();
    let first = null, last = null, lo = null, hi = null;
    for (let r = 0; r < g.numRows(); r++) {
      const t = g.getValue(r, 0);
      if (t < x0 || t > x1) continue;
      if (first === null) first = t;
      last = t;
      for (let j = 1; j < labels.length; j++) {
        const y = g.getValue(r, j);
        if (!vis[j - 1] || y === null || y === undefined || !Number.isFinite(y)) continue;
        if (lo === null || y < lo[1]) lo = [t, y, labels[j]];
        if (hi === null || y > hi[1]) hi = [t, y, labels[j]];
      }
    }
    const shows = p => {
      if (!p) return null;
      let rect = div.getBoundingClientRect();
      if (rect.top < 0 || rect.bottom > innerHeight) {
        div.scrollIntoView({block: "center"});
        rect = div.getBoundingClientRect();
      }
      const [dx, dy] = g.toDomCoords(p[0], p[1]);
      const inside = dx >= area.x - 0.5 && dx <= area.x + area.w + 0.5 &&
                     dy >= area.y - 0.5 && dy <= area.y + area.h + 0.5;
      // The pixel of the point, kept a pixel inside the area (a point on its edge).
      const px = rect.left + Math.min(Math.max(dx, area.x + 1), area.x + area.w - 1);
      const py = rect.top + Math.min(Math.max(dy, area.y + 1), area.y + area.h - 1);
      const el = document.elementFromPoint(px, py);
      const named = el ? (el.closest("[id], [class]") || el) : null;  // the legend, not its span
      const name = named ? named.tagName.toLowerCase() + (named.id ? "#" + named.id : "") +
                           (typeof named.className === "string" && named.className.trim() ?
                            "." + named.className.trim().split(/\s+/).join(".") : "") :
                           "nothing";
      return {inside: inside, on_top: name,
              canvas: !!el && el.tagName === "CANVAS" && el.closest(".chart") === div};
    };
    out.push({id: c.def.id, x: [x0, x1], y: [y0, y1], rows: g.numRows(), first: first,
              last: last, lo: lo, hi: hi, lo_shows: shows(lo), hi_shows: shows(hi)});
  }
  return out;
})()"""


def ranges(b):
    """[{id, x, y, rows, first, last, lo, hi, lo_shows, hi_shows}] for each chart."""
    return b.evaluate(_JS, timeout_s=30)


def problems_of(got, what, window=None, history_s=None, last_t=None):
    out = []
    for c in got:
        name = "%s, %s chart" % (what, c["id"])
        if c["first"] is None or c["lo"] is None:
            out.append("%s: no data inside its x range %s (%d rows)" % (name, c["x"], c["rows"]))
            continue
        x0, x1 = c["x"]
        if window is not None:
            if abs(x0 - window[0]) > 1e-6 or abs(x1 - window[1]) > 1e-6:
                out.append("%s: x range %s, the window is %s" % (name, c["x"], list(window)))
            if c["first"] - x0 > SAMPLE_SLACK_S or x1 - c["last"] > SAMPLE_SLACK_S:
                out.append("%s: x range %s, its data span [%s, %s]" %
                           (name, c["x"], c["first"], c["last"]))
        else:
            if abs(x0 - c["first"]) > 1e-6 or abs(x1 - c["last"]) > 1e-6:
                out.append("%s: x range %s, its data span [%s, %s]" %
                           (name, c["x"], c["first"], c["last"]))
            if history_s is not None and x1 - x0 > history_s + SAMPLE_SLACK_S:
                out.append("%s: x range %s is longer than the history's %s s" %
                           (name, c["x"], history_s))
            if last_t is not None and abs(x1 - last_t) > 1e-6:
                out.append("%s: x range %s does not end at the newest point, %s s" %
                           (name, c["x"], last_t))
        y0, y1 = c["y"]
        lo, hi = c["lo"], c["hi"]
        if lo[1] < y0 or hi[1] > y1:
            out.append("%s: y range [%.4g, %.4g] does not contain its data [%.4g (%s at %s s), "
                       "%.4g (%s at %s s)]" % (name, y0, y1, lo[1], lo[2], lo[0], hi[1], hi[2],
                                               hi[0]))
        elif hi[1] > lo[1] and (hi[1] - lo[1]) < 0.5 * (y1 - y0):
            out.append("%s: y range [%.4g, %.4g] is more than twice its data's [%.4g, %.4g]" %
                       (name, y0, y1, lo[1], hi[1]))
        for key, p in (("lo_shows", lo), ("hi_shows", hi)):
            s = c[key]
            if not s["inside"] or not s["canvas"]:
                out.append("%s: its %s %.4g (%s at %s s) %s" % (
                    name, "min" if key == "lo_shows" else "max", p[1], p[2], p[0],
                    "is outside the plot area" if not s["inside"] else
                    "is hidden: %s is drawn over it" % s["on_top"]))
    return out


def check(b, what, window=None, history_s=None, last_t=None):
    """The problems of every chart of the page in b (empty: none); see the module's doc."""
    return problems_of(ranges(b), what, window, history_s, last_t)


def summary(got):
    return json.dumps({c["id"]: {"x": c["x"], "y": c["y"]} for c in got})
