"""Opens a photongate report page (report.html) in headless Chromium and checks it as a reader
would see it: the page loads without a script or resource error and fetches nothing, every image
decodes, and every figure the page shows equals the JSON it names (data-json="FILE#POINTER",
apps/pipeline/report_page.h), to the decimals shown.

  /usr/bin/python3 tests/report/check_report_page.py out/demo/linear/report.html [--require FILE#PTR ...]

Exit 0 if the page passes, 1 with the problems listed otherwise. Used by test_report_pages.py.
"""
import argparse
import html
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

# Runs before anything else on the page: a Content-Security-Policy that lets the page use only
# what it holds (data: images, inline style and script), the errors (policy violations, script
# errors and failed resources, in the capture phase), then after the load event every image
# decoded and what is shown.
# Synchronous on purpose: headless Chromium's virtual time can run out while an asynchronous
# image decode is pending.
PROBE = r"""<meta http-equiv="Content-Security-Policy"
 content="default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'">
<script>
window.__pg = {errors: []};
// The policy above allows only what the page itself holds: any fetch (a stylesheet, a CSS
// url(), an image from a file) is a violation, reported here.
addEventListener('securitypolicyviolation', e => __pg.errors.push('fetched ' + e.blockedURI +
    ' (' + e.violatedDirective + '): the page must be self-contained'));
addEventListener('error', e => __pg.errors.push(e.message ||
    ('resource failed: ' + (e.target && (e.target.currentSrc || e.target.src || e.target.href)))), true);
addEventListener('unhandledrejection', e => __pg.errors.push('unhandled rejection: ' + e.reason));
addEventListener('load', () => {
  // After the load event every image has loaded or failed; drawing each onto a canvas decodes it
  // in full (a data: image does not taint the canvas, so its pixels can be read back).
  const images = [...document.images].map(im => {
    const r = {alt: im.alt, ok: false, w: im.naturalWidth, h: im.naturalHeight};
    try {
      if (!im.complete || im.naturalWidth === 0 || im.naturalHeight === 0) { r.error = 'not loaded'; return r; }
      const c = document.createElement('canvas');
      c.width = im.naturalWidth, c.height = im.naturalHeight;
      const g = c.getContext('2d');
      g.drawImage(im, 0, 0);
      const px = g.getImageData(0, 0, c.width, c.height).data;
      let opaque = 0;
      for (let i = 3; i < px.length; i += 4) opaque += px[i] > 0;
      r.opaque_fraction = opaque / (c.width * c.height);
      r.ok = r.opaque_fraction > 0.99;
      if (!r.ok) r.error = 'drawn pixels mostly transparent';
    } catch (err) { r.error = String(err); }
    return r;
  });
  const values = [...document.querySelectorAll('[data-json]')].map(el => ({
    src: el.dataset.json, decimals: el.dataset.decimals === undefined ? null : Number(el.dataset.decimals),
    isnull: el.hasAttribute('data-null'), type: el.dataset.type || 'number', text: el.textContent}));
  const cards = [...document.querySelectorAll('.card .v')].map(v => v.querySelector('[data-json]') !== null);
  const resources = performance.getEntriesByType('resource').map(r => r.name).filter(n => !n.startsWith('data:'));
  const out = document.createElement('pre');
  out.id = 'pg-check';
  out.textContent = JSON.stringify({errors: __pg.errors, images, values, cards, resources, title: document.title});
  document.body.appendChild(out);
});
</script>"""


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def browse(page_path, timeout_s=120):
    """The probe's findings for the page, as Chromium rendered it."""
    with open(page_path, encoding="utf-8") as f:
        text = f.read()
    head = text.find("<head>")
    if head < 0:
        raise AssertionError(f"{page_path}: no <head>")
    probed = text[: head + 6] + PROBE + text[head + 6:]
    with tempfile.TemporaryDirectory(prefix="photongate_page_") as tmp:
        copy = os.path.join(tmp, "page.html")
        with open(copy, "w", encoding="utf-8") as f:
            f.write(probed)
        cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               "--user-data-dir=" + os.path.join(tmp, "profile"), "--virtual-time-budget=20000",
               "--dump-dom", "file://" + copy]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    m = re.search(r'<pre id="pg-check">(.*?)</pre>', res.stdout, re.S)
    if not m:
        raise AssertionError(f"{page_path}: Chromium did not finish the page (exit {res.returncode}); "
                             f"stderr tail: {res.stderr[-800:]}")
    return json.loads(html.unescape(m.group(1)))


def resolve(base_dir, src, cache):
    """The value at FILE#POINTER (FILE relative to the page), or KeyError."""
    rel, _, pointer = src.partition("#")
    path = os.path.join(base_dir, rel)
    if path not in cache:
        with open(path, encoding="utf-8") as f:
            cache[path] = json.load(f)
    v = cache[path]
    if pointer == "":
        return v
    for tok in pointer.lstrip("/").split("/"):
        tok = tok.replace("~1", "/").replace("~0", "~")
        v = v[int(tok)] if isinstance(v, list) else v[tok]
    return v


def check(page_path, require=(), min_images=0):
    """Problems found (empty = the page passes) and the probe's findings."""
    found = browse(page_path)
    base = os.path.dirname(os.path.abspath(page_path))
    problems = [f"page error: {e}" for e in found["errors"]]
    problems += [f"fetched a resource (the page must be self-contained): {r}" for r in found["resources"]]
    if not found["title"]:
        problems.append("no <title>")
    for im in found["images"]:
        if not im["ok"]:
            problems.append(f"image does not decode: {im['alt']!r} ({im.get('error', 'zero size')})")
    if len(found["images"]) < min_images:
        problems.append(f"{len(found['images'])} images, expected at least {min_images}")
    if not all(found["cards"]):
        problems.append("a summary card shows a value with no data-json source")
    cache, shown = {}, set()
    for v in found["values"]:
        src, text = v["src"], v["text"].strip()
        rel = src.partition("#")[0]
        try:
            want = resolve(base, src, cache)
        except (KeyError, IndexError, TypeError):
            want = None  # the file has nothing there
        except (ValueError, OSError) as e:  # no such file, or not JSON
            problems.append(f"{src}: its file {rel} cannot be read ({e})")
            continue
        if v["isnull"]:
            if want is not None:
                problems.append(f"{src}: shown as n/a but the file has {want!r}")
            continue  # n/a does not count as showing a required value
        shown.add(src)
        if want is None:
            problems.append(f"{src}: shown as {text!r} but absent or null in the file")
        elif v["type"] == "string":
            if text != want:
                problems.append(f"{src}: shown {text!r}, file {want!r}")
        elif v["type"] == "json":
            if json.loads(text) != want:
                problems.append(f"{src}: shown {text!r}, file {want!r}")
        else:
            try:
                x = float(text.replace("\u2212", "-"))
            except ValueError:
                problems.append(f"{src}: shown {text!r}, not a number")
                continue
            d = v["decimals"]
            tol = 0.5 * 10.0 ** (-d) * (1 + 1e-9) + 1e-12 * abs(float(want))
            if not isinstance(want, (int, float)) or abs(x - float(want)) > tol:
                problems.append(f"{src}: shown {text} ({d} decimals), file {want!r}")
    for r in require:
        if r not in shown:
            problems.append(f"{r}: required on the page, not shown")
    return problems, found


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("page")
    ap.add_argument("--require", nargs="*", default=[], help="FILE#POINTER values the page must show")
    ap.add_argument("--min-images", type=int, default=0)
    a = ap.parse_args()
    if not chromium():
        print("check_report_page: chromium not found (scripts/install-deps.sh installs it)", file=sys.stderr)
        return 1
    problems, found = check(a.page, a.require, a.min_images)
    print(f"{a.page}: {len(found['values'])} sourced values, {len(found['images'])} images")
    for p in problems:
        print("  " + p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
