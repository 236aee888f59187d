#!/usr/bin/env python3
"""Checks what tests/e2e/run_preview_vm.sh left: two real-time runs on the pair at M = 10 on a
replayed wind file, compensation.preview none and wind, and the same two offline.

  - the campaign exited 0, both runs completed;
  - with preview the real-time run's raw relative acceleration deviation (against the undelayed
    turbine) is at most half the run's without it (offline: a thirteenth);
  - each real-time run's raw deviation beside its offline twin's, printed.
Exit 1 on the first failure."""
import sys
from pathlib import Path

from checks import check, finish, load


def main(out):
    out = Path(out)
    rc = (out / "campaign.rc").read_text().strip() if (out / "campaign.rc").exists() else "?"
    check(rc == "0", f"the real-time campaign exited 0 (got {rc})")
    summary = load(out / "c" / "summary.json") or {}
    rt = {}
    for r in summary.get("runs", []):
        p = r.get("params", {}).get("compensation.preview")
        rt[p] = r
    raw = {}
    for p in ("none", "wind"):
        off = load(out / f"offline_{p}.json") or {}
        off = off.get("metrics", off)
        r = rt.get(p)
        check(r is not None, f"the real-time run with preview {p}")
        if r is None:
            continue
        m = r["metrics"]
        check(m.get("stable") is True, f"preview {p}: completed ({m.get('outcome')})")
        raw[p] = m.get("acc_dev_rms_rel_raw")
        t = r.get("realtime") or {}
        print(f"     preview {p}: raw acc rel {raw[p]} (offline {off.get('acc_dev_rms_rel_raw')}), "
              f"raw speed {m.get('speed_dev_rms_radps_raw')} rad/s (offline "
              f"{off.get('speed_dev_rms_radps_raw')}), aligned acc rel {m.get('acc_dev_rms_rel')} "
              f"(offline {off.get('acc_dev_rms_rel')}); prediction RMS "
              f"{t.get('prediction_rms_radps')} rad/s, overruns {t.get('overruns')}, feedback "
              f"missing {t.get('feedback_missing')}")
    if raw.get("none") is not None and raw.get("wind") is not None:
        check(raw["wind"] <= 0.5 * raw["none"],
              f"preview halves the raw deviation at least ({raw['wind']:.4f} against "
              f"{raw['none']:.4f})")
    return finish("preview")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
