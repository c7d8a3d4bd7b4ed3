#!/usr/bin/env python3
"""Drives the boresim web page in headless Chromium (selenium 4) against a running server.

    drive.py BASE_URL [--update-screenshots]

Steps (each prints one line with its time; the first failure exits 1 naming the step):
  a.  safe depth, standard bar: the form's defaults → the safe depth shown and the lobes plot loaded
  a2. safe depth with the impact damper: 202 → progress → the answer with ζ_eq
  a3. safe depth from tap-test modes (rows in Hz, N/µm, %) equals the API's answer for the SI document
  b.  an frf_sweep submitted in the Jobs tab: its row's progress moves while it runs
  c.  one job of every kind succeeds and its result view shows its plots (recordings uploaded in the page)
  d.  a slow sweep cancelled with its row's cancel button reaches `cancelled`
  e.  after every step: no SEVERE browser log entry, no window error or unhandled rejection
  f.  screenshots in target/browser/ (and tests/browser/screenshots/ with --update-screenshots)
"""
import argparse
import json
import re
import shutil
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

try:
    from PIL import Image
except ImportError:  # screenshots stay as Chromium writes them
    Image = None
from selenium import webdriver
from selenium.common.exceptions import StaleElementReferenceException, WebDriverException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

ROOT = Path(__file__).resolve().parents[2]
JOBS = Path(__file__).resolve().parent / "jobs"
OUT = ROOT / "target" / "browser"
SHOTS = ROOT / "tests" / "browser" / "screenshots"
DOWNLOADS = OUT / "downloads"
DATA = ROOT / "tests" / "data"
LD7_CSV = DATA / "hammer-ld3-9-control" / "LD7_hit1.csv"
STEEL_LVM = DATA / "real" / "steel-cantilever-impulse" / "timeseries_data.lvm"
MAX_SHOT_BYTES = 250_000

HOOKS = """
window.__errors = [];
window.addEventListener('error', (e) => window.__errors.push('error: ' + (e.message || e.type) + ' @ ' + (e.filename || '') + ':' + (e.lineno || '')));
window.addEventListener('unhandledrejection', (e) => window.__errors.push('unhandledrejection: ' + (e.reason && (e.reason.stack || e.reason.message) || e.reason)));
"""

CHROME_FLAGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--window-size=1280,900", "--disable-dev-shm-usage",
]


class StepFailed(Exception):
    pass


def wait_for(predicate, timeout, what, interval=0.1):
    """Polls `predicate` until it returns a truthy value (returned) or `timeout` seconds pass (StepFailed)."""
    deadline = time.monotonic() + timeout
    last_error = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except (StaleElementReferenceException, WebDriverException) as e:
            last_error = e
        time.sleep(interval)
    extra = f" (last error: {last_error.msg if hasattr(last_error, 'msg') else last_error})" if last_error else ""
    raise StepFailed(f"timed out after {timeout:.0f} s waiting for {what}{extra}")


class Driver:
    def __init__(self, base, profile):
        opts = webdriver.ChromeOptions()
        opts.binary_location = "/usr/bin/chromium"
        for flag in CHROME_FLAGS:
            opts.add_argument(flag)
        opts.add_argument(f"--user-data-dir={profile}")
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        self.d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
        self.d.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": HOOKS})
        # --window-size is the outer size; make the page itself 1280 × 900 (the screenshots' size)
        inner = self.d.execute_script("return [window.outerWidth - window.innerWidth, window.outerHeight - window.innerHeight]")
        self.d.set_window_size(1280 + inner[0], 900 + inner[1])
        DOWNLOADS.mkdir(parents=True, exist_ok=True)
        for old in DOWNLOADS.iterdir():
            old.unlink()
        self.d.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(DOWNLOADS)})
        self.base = base.rstrip("/")
        self.shots = {}

    def js(self, script, *args):
        return self.d.execute_script(script, *args)

    def q(self, css):
        return self.d.find_element(By.CSS_SELECTOR, css)

    def click(self, css):
        el = self.q(css)
        self.js("arguments[0].scrollIntoView({block: 'center'})", el)
        el.click()

    def set_value(self, css, value):
        """Sets an input's value as a user would leave it (input + change events)."""
        self.js("const e = document.querySelector(arguments[0]); e.value = arguments[1];"
                "e.dispatchEvent(new Event('input', {bubbles: true})); e.dispatchEvent(new Event('change', {bubbles: true}));",
                css, value)

    def goto(self, view):
        self.click(f"#nav-{view}")
        wait_for(lambda: self.js(f"return !document.querySelector('#view-{view}').hidden"), 5, f"the {view} tab")

    def check_console(self):
        """Step e: SEVERE log entries, window errors and unhandled rejections fail the step; warnings are shown."""
        logs = self.d.get_log("browser")
        for entry in logs:
            if entry["level"] == "WARNING":
                print(f"   browser warning: {entry['message']}")
        severe = [e["message"] for e in logs if e["level"] == "SEVERE"]
        errors = self.js("return window.__errors || []")
        if severe or errors:
            raise StepFailed("console errors: " + "; ".join(severe + errors))

    def check_labels(self):
        """Every form control of the page has a label (a <label> or aria-label)."""
        missing = self.js("return Array.from(document.querySelectorAll('input, select, textarea'))"
                          ".filter((e) => e.type !== 'hidden' && !e.hidden && !(e.labels && e.labels.length) && !e.getAttribute('aria-label'))"
                          ".map((e) => e.id || e.className || e.outerHTML.slice(0, 80))")
        if missing:
            raise StepFailed(f"form controls without a label: {missing}")

    def screenshot(self, name):
        """Saves a PNG of the page, reduced to a 256-colour palette (UI screenshots look the same, ~2.5× smaller)."""
        OUT.mkdir(parents=True, exist_ok=True)
        path = OUT / name
        self.d.save_screenshot(str(path))
        if Image is not None:
            with Image.open(path) as im:
                small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
            small.save(path, optimize=True)
        size = path.stat().st_size
        if size > MAX_SHOT_BYTES:
            raise StepFailed(f"screenshot {name} is {size} bytes (> {MAX_SHOT_BYTES})")
        self.shots[name] = path

    # ---------------------------------------------------------------- job helpers
    def submit_job_document(self, doc):
        """Submits a job document through the Jobs tab's box; returns the new job's id (the page opens its view)."""
        self.goto("jobs")
        if not self.js("return document.querySelector('#job-submit-box').open"):
            self.click("#job-submit-box summary")
        previous = self.js("return document.querySelector('#job-view').dataset.jobId || ''")
        self.set_value("#job-doc", json.dumps(doc, indent=1))
        self.click("#job-submit")

        def opened():
            errors = self.js("const b = document.querySelector('#job-errors'); return b.hidden ? '' : b.textContent")
            if errors:
                raise StepFailed(f"the page showed a problem for the {doc.get('kind')} document: {errors}")
            jid = self.js("return document.querySelector('#job-view').dataset.jobId || ''")
            return jid if jid and jid != previous else None
        return wait_for(opened, 15, f"the {doc.get('kind')} job's view to open")

    def wait_result_view(self, view_css, job_id, timeout, what):
        """Waits until the result view shows the job finished and loaded; checks its plots. Returns the status."""
        def ready():
            state = self.js("const v = document.querySelector(arguments[0]);"
                            "return v && v.dataset.jobId === arguments[1] ? [v.dataset.state, v.dataset.status] : null",
                            view_css, job_id)
            return state if state and state[0] in ("ready", "error") else None
        state, status = wait_for(ready, timeout, f"{what}: the result view of job {job_id}", interval=0.25)
        if state == "error" or status != "succeeded":
            text = self.q(view_css).text
            raise StepFailed(f"{what}: job {job_id} ended {status} (view {state}): {text[:600]}")
        plots = self.js("return Array.from(document.querySelectorAll(arguments[0] + ' img.plot'))"
                        ".map((i) => [i.dataset.plotName, i.complete, i.naturalWidth])", view_css)
        if not plots:
            raise StepFailed(f"{what}: the result view of job {job_id} shows no plot")
        bad = [p for p in plots if not (p[1] and p[2] > 0)]
        if bad:
            raise StepFailed(f"{what}: plots not shown (naturalWidth 0): {[p[0] for p in bad]}")
        # a value the page failed to format shows up as a JavaScript literal in the text
        leaked = re.findall(r"\b(?:false|true|undefined|NaN|null|\[object Object\])\b", self.q(view_css).text)
        if leaked:
            raise StepFailed(f"{what}: the result view of job {job_id} shows raw values {sorted(set(leaked))}")
        if not self.js("return document.querySelectorAll(arguments[0] + ' a.export').length", view_css):
            raise StepFailed(f"{what}: the result view of job {job_id} has no export link")
        return [p[0] for p in plots]

    def row_state(self, job_id):
        return self.js("const r = document.querySelector(`#jobs-table tr[data-job-id='${arguments[0]}']`);"
                       "if (!r) return null; const p = r.querySelector('.progress');"
                       "return [r.dataset.status, p ? Number(p.dataset.progress) : null]", job_id)


def load_job(name, refs=None):
    text = (JOBS / name).read_text()
    for placeholder, ref in (refs or {}).items():
        text = text.replace(f'"upload:{placeholder}"', json.dumps(ref))
    return json.loads(text)


def api_safe_depth(b, doc):
    """The API's safe depth for a document (straight to the server, not through the page)."""
    req = urllib.request.Request(b.base + "/v1/safe-depth", data=json.dumps(doc).encode(),
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as resp:
        return json.load(resp)["safe_depth_m"]


# ---------------------------------------------------------------- the steps
def step_a(b):
    b.d.get(b.base + "/")
    wait_for(lambda: b.q("#sd-form").is_displayed(), 10, "the safe-depth form")
    b.click("#sd-submit")
    text = wait_for(lambda: re.search(r"\d", b.q("#sd-safe-depth").text) and b.q("#sd-safe-depth").text, 60,
                    "#sd-safe-depth to show a number")
    wait_for(lambda: b.js("const i = document.querySelector('#sd-plot');"
                          "return i.tagName === 'IMG' && !i.hidden && i.complete && i.naturalWidth > 0"), 60,
             "#sd-plot to load (naturalWidth > 0)")
    value = float(b.js("return document.querySelector('#sd-safe-depth').dataset.valueM"))
    # the form's defaults are examples/thesis/safe_depth_ld7_standard.json in mm, GPa, N/mm², %: the same answer
    expected = api_safe_depth(b, json.loads((ROOT / "examples" / "thesis" / "safe_depth_ld7_standard.json").read_text()))
    if abs(value / expected - 1) > 1e-9:
        raise StepFailed(f"safe depth {value} m from the form's defaults, the API answers {expected} m for the example")
    rows = b.js("return document.querySelectorAll('#sd-better tbody tr').length")
    if rows < 1 or "Chatter frequency" not in b.q("#sd-numbers").text:
        raise StepFailed(f"the answer lacks its numbers or better speeds ({rows} rows): {b.q('#sd-result').text[:300]!r}")
    if "mm" not in text or "µm" not in text:
        raise StepFailed(f"#sd-safe-depth lacks its units: {text!r}")
    b.screenshot("safe-depth.png")
    b.check_labels()
    return f"{text.strip()}"


def step_a2(b):
    b.click("#sd-damper")
    b.set_value("#sd-sweep-points", "6")
    b.set_value("#sd-sweep-ensemble", "1")
    b.click("#sd-submit")
    wait_for(lambda: b.q("#sd-progress").is_displayed(), 20, "#sd-progress while the damper's ζ_eq is computed")
    wait_for(lambda: not b.q("#sd-progress").is_displayed(), 120, "the damper sweep to finish", interval=0.25)
    err = b.js("const e = document.querySelector('#sd-errors'); return e.hidden ? '' : e.textContent")
    if err:
        raise StepFailed(f"the damper request failed: {err}")
    if "ζ_eq" not in b.q("#sd-numbers").text:
        raise StepFailed(f"the damper answer does not show ζ_eq: {b.q('#sd-result').text[:400]!r}")
    text = b.q("#sd-safe-depth").text.strip()
    b.click("#sd-damper")  # back to the standard bar
    return text


def step_a3(b):
    """Tap-test modes instead of the bar model: the page's answer equals the API's for the same SI document."""
    b.click("#sd-source-modes")
    before = b.js("return document.querySelector('#sd-safe-depth').dataset.valueM")
    b.click("#sd-submit")
    wait_for(lambda: b.js("return document.querySelector('#sd-safe-depth').dataset.valueM") != before, 30,
             "the tap-test answer")
    value = float(b.js("return document.querySelector('#sd-safe-depth').dataset.valueM"))
    doc = {"modes": [{"natural_frequency_hz": 725.15, "stiffness_n_m": 852400.0, "damping_ratio": 0.0045, "direction_deg": 0.0}],
           "cutting": {"specific_cutting_force_n_m2": 2e9, "cutting_speed_m_min": 360.0, "bore_diameter_m": 0.04,
                       "safety_factor": 1.5},
           "search_range_rpm": {"from": 1000.0, "to": 6000.0}}
    expected = api_safe_depth(b, doc)
    if abs(value / expected - 1) > 1e-9:
        raise StepFailed(f"tap-test safe depth {value} m, the API answers {expected} m for the same modes")
    b.click("#sd-source-bar")
    return b.q("#sd-safe-depth").text.strip()


def step_b(b):
    job_id = b.submit_job_document(load_job("frf_sweep.json"))  # its view (right) stays open beside the list
    seen, shot, t0 = [], 0, time.monotonic()
    while True:
        state = b.row_state(job_id)
        if state:
            status, progress = state
            if status == "running" and progress is not None and (not seen or seen[-1] != progress):
                seen.append(progress)
            # jobs.png: the list with the job running (taken again once its bar is a third full)
            if status == "running" and 0 < progress < 1 and (shot == 0 or (shot == 1 and progress >= 0.33)):
                b.js("document.querySelector('#job-submit-box').open = false")
                b.screenshot("jobs.png")
                shot += 1
            if status in ("succeeded", "failed", "cancelled"):
                break
        if time.monotonic() - t0 > 120:
            raise StepFailed(f"frf_sweep job {job_id} not finished after 120 s (progress seen {seen})")
        time.sleep(0.1)
    elapsed = time.monotonic() - t0
    inside = sorted({p for p in seen if 0 < p < 1})
    if status != "succeeded":
        raise StepFailed(f"frf_sweep job {job_id} ended {status}")
    if len(inside) < 2 and not any(p < 1 for p in seen):
        raise StepFailed(f"the row's data-progress did not move while running: {seen}")
    if not shot:
        raise StepFailed("never saw the job running with 0 < progress < 1 (no jobs.png)")
    b.click(f"#jobs-table tr[data-job-id='{job_id}'] td.kind")
    plots = b.wait_result_view("#job-view", job_id, 30, "frf_sweep")
    b.js("document.querySelector('#job-submit-box').open = false; window.scrollTo(0, 0)")
    b.screenshot("result.png")
    # an export downloads with the page's fetch → blob → <a download>
    link = b.q("#job-view a.export[data-format='csv']")
    filename = link.get_attribute("download")
    b.click("#job-view a.export[data-format='csv']")
    wait_for(lambda: (DOWNLOADS / filename).is_file() and (DOWNLOADS / filename).stat().st_size > 0, 15,
             f"the CSV export {filename} to download")
    return (f"job ran {elapsed:.1f} s, row progress {len(seen)} values ({', '.join(f'{p:.2f}' for p in inside[:5])}…), "
            f"plots {plots}, {filename} downloaded"), job_id


def step_c(b, frf_job):
    done = {"frf_sweep": frf_job}
    # jobs of the kinds without files: submitted in the Jobs tab, then opened by clicking their rows
    for kind in ("modal", "forced_response", "parametric_map", "stability"):
        done[kind] = b.submit_job_document(load_job(f"{kind}.json"))
    times = {}
    for kind, job_id in done.items():
        t0 = time.monotonic()
        b.goto("jobs")
        wait_for(lambda: b.row_state(job_id), 10, f"the {kind} job's row")
        b.click(f"#jobs-table tr[data-job-id='{job_id}'] td.kind")
        plots = b.wait_result_view("#job-view", job_id, 90, kind)
        times[kind] = f"{len(plots)} plots"
    # recordings: both files uploaded in the Recordings tab
    b.goto("recordings")
    b.q("#rec-files").send_keys(f"{LD7_CSV}\n{STEEL_LVM}")
    b.click("#rec-upload")
    wait_for(lambda: len(b.d.find_elements(By.CSS_SELECTOR, "#rec-entries .rec-entry")) == 2
             and b.js("return !document.querySelector('#rec-upload').disabled"), 30, "two upload entries")
    err = b.js("const e = document.querySelector('#rec-upload-errors'); return e.hidden ? '' : e.textContent")
    if err:
        raise StepFailed(f"upload failed: {err}")
    refs = b.js("return Object.fromEntries(Array.from(document.querySelectorAll('.rec-entry'))"
                ".map((e) => [e.querySelector('legend').textContent.trim(), e.dataset.ref]))")
    if set(refs) != {LD7_CSV.name, STEEL_LVM.name} or not all(r.startswith("upload:") for r in refs.values()):
        raise StepFailed(f"unexpected upload entries {refs}")
    # recording_analysis of the CSV through the form (its header fills time column and channels)
    csv_entry, lvm_entry = "#rec-entries .rec-entry:nth-of-type(1)", "#rec-entries .rec-entry:nth-of-type(2)"
    b.click(f"{lvm_entry} .r-include")
    b.set_value(f"{csv_entry} .r-overhang", "112")
    b.set_value(f"{csv_entry} .r-sensor", "20")
    b.set_value(f"{csv_entry} .r-impact", "0")
    b.set_value("#rec-kind", "impact")
    b.set_value("#rec-fmin", "100")
    b.set_value("#rec-fmax", "5000")
    b.set_value("#rec-max-modes", "3")
    b.click("#rec-show-doc")
    manifest = json.loads(b.q("#rec-doc").get_attribute("value"))
    expected = load_job("recording_analysis.json", refs)
    if manifest != expected:
        raise StepFailed(f"the form's manifest differs from jobs/recording_analysis.json:\n{json.dumps(manifest)}\n{json.dumps(expected)}")
    b.click("#rec-analyze")
    rec_job = wait_for(lambda: b.js("return document.querySelector('#rec-job-view').dataset.jobId"), 15,
                       "the recording_analysis job's view")
    plots = b.wait_result_view("#rec-job-view", rec_job, 90, "recording_analysis")
    view_text = b.q("#rec-job-view").text
    if not re.search(r"\b76[34]\.\d", view_text):
        raise StepFailed("the recording_analysis view does not show LD7's first mode (≈ 763.7 Hz)")
    times["recording_analysis"] = f"{len(plots)} plots"
    # reconcile: a job document naming the uploaded LVM, pasted into the Recordings tab
    b.set_value("#rec-doc", json.dumps(load_job("reconcile.json", refs), indent=1))
    b.click("#rec-doc-submit")
    rc_job = wait_for(lambda: (lambda j: j if j and j != rec_job else None)(
        b.js("return document.querySelector('#rec-job-view').dataset.jobId")), 15, "the reconcile job's view")
    plots = b.wait_result_view("#rec-job-view", rc_job, 120, "reconcile")
    times["reconcile"] = f"{len(plots)} plots"
    b.check_labels()
    return ", ".join(f"{k} {v}" for k, v in times.items())


def step_d(b):
    job_id = b.submit_job_document(load_job("frf_sweep_slow.json"))
    b.js("window.location.hash = '#jobs'")
    wait_for(lambda: (b.row_state(job_id) or [None])[0] == "running", 60, "the slow sweep to start running")
    t0 = time.monotonic()
    b.click(f"#jobs-table tr[data-job-id='{job_id}'] button.cancel")
    wait_for(lambda: (b.row_state(job_id) or [None])[0] == "cancelled", 60, "the row's data-status to be cancelled",
             interval=0.2)
    return f"cancelled {time.monotonic() - t0:.1f} s after the click"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("base")
    ap.add_argument("--update-screenshots", action="store_true")
    args = ap.parse_args()
    profile = tempfile.mkdtemp(prefix="boresim-chromium-")
    b = None
    t_all = time.monotonic()
    try:
        b = Driver(args.base, profile)
        frf_job = None

        def run(label, fn, *fargs):
            t0 = time.monotonic()
            try:
                out = fn(b, *fargs)
                b.check_console()
            except Exception as e:  # noqa: BLE001 — any failure fails the step, named
                why = str(e) if isinstance(e, StepFailed) else f"{type(e).__name__}: {getattr(e, 'msg', None) or e}"
                print(f"FAIL {label} ({time.monotonic() - t0:.1f} s): {why}")
                try:
                    b.d.save_screenshot(str(OUT / f"failed-{label.split('.')[0]}.png"))
                except WebDriverException:
                    pass
                sys.exit(1)
            info = out[0] if isinstance(out, tuple) else out
            print(f"ok   {label:<42} {time.monotonic() - t0:6.1f} s  {info}", flush=True)
            return out

        OUT.mkdir(parents=True, exist_ok=True)
        for stale in OUT.glob("failed-*.png"):
            stale.unlink()
        run("a. safe depth, standard bar", step_a)
        run("a2. safe depth, impact damper (202 flow)", step_a2)
        run("a3. safe depth, tap-test modes", step_a3)
        _, frf_job = run("b. frf_sweep progress in the job list", step_b)
        run("c. every kind succeeds, plots shown", step_c, frf_job)
        run("d. cancel a slow sweep from its row", step_d)
        print(f"ok   e. no console errors after any step")
        if args.update_screenshots:
            SHOTS.mkdir(parents=True, exist_ok=True)
            for name, path in b.shots.items():
                shutil.copyfile(path, SHOTS / name)
        where = f"{OUT}" + (f" and {SHOTS}" if args.update_screenshots else "")
        print(f"ok   f. screenshots {sorted(b.shots)} in {where}")
        print(f"== browser test passed in {time.monotonic() - t_all:.1f} s")
    finally:
        if b is not None:
            b.d.quit()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    main()
