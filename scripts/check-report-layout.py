#!/usr/bin/env python3
"""The report page as a reader's browser lays it out: headless Chromium at each width (1400 and
800 px by default) loads a copy of REPORT_DIR/index.html with a check appended, which opens
every folded part (details) and records the page's scroll width, every image that did not load,
and every image, table, figure or text block that reaches past the window (a table inside its
scroll box may). Prints one line a width; nothing is written into REPORT_DIR. Exit 0 when every
width is clean, 1 when not, 2 when Chromium or the page is missing.
Usage: check-report-layout.py REPORT_DIR [WIDTH ...]"""
import html
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import urllib.parse

CHECK = """<script>
window.addEventListener('load', () => {
  document.querySelectorAll('details').forEach(d => { d.open = true; });  // what a reader unfolds
  const w = window.innerWidth, doc = document.documentElement;
  const imgs = [...document.images];
  const broken = imgs.filter(i => !i.complete || i.naturalWidth === 0).map(i => i.getAttribute('src'));
  const cut = [...document.querySelectorAll('img, table, figure, nav, p, h1, h2, h3')]
    .filter(e => e.getBoundingClientRect().right > w + 0.5 && !e.closest('.scroll'))
    .map(e => e.tagName + ':' + (e.getAttribute('src') || e.textContent.slice(0, 30)));
  document.body.setAttribute('data-check', JSON.stringify(
    {width: w, scrollWidth: doc.scrollWidth, images: imgs.length, broken: broken, cut: cut}));
});
</script>"""


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    folder = os.path.abspath(sys.argv[1])
    widths = [int(w) for w in sys.argv[2:]] or [1400, 800]
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    page = os.path.join(folder, "index.html")
    if not browser or not os.path.exists(page):
        print(f"check-report-layout: {'no chromium on PATH' if not browser else page + ' is missing'}",
              file=sys.stderr)
        return 2
    # The probe lives in a folder of its own (nothing is written into the report's), its
    # relative links resolved against the report's folder.
    scratch = tempfile.mkdtemp(prefix="coreg-layout-")
    probe = os.path.join(scratch, "index.html")
    with open(page, encoding="utf-8") as f:
        text = f.read()
    base = "<base href='file://" + urllib.parse.quote(folder) + "/'>"
    with open(probe, "w", encoding="utf-8") as f:
        f.write(text.replace("<head>", "<head>" + base, 1).replace("</body>", CHECK + "</body>"))
    clean = True
    try:
        for w in widths:
            dom = subprocess.run(
                [browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                 f"--window-size={w},1000", "--virtual-time-budget=10000", "--dump-dom",
                 "file://" + probe], capture_output=True, text=True, timeout=120).stdout
            m = re.search(r'data-check="([^"]*)"', dom)
            if not m:
                print(f"{w} px: the check did not run", file=sys.stderr)
                clean = False
                continue
            r = json.loads(html.unescape(m.group(1)))
            ok = r["scrollWidth"] <= r["width"] and not r["broken"] and not r["cut"]
            clean = clean and ok
            print(f"{w} px: {'ok' if ok else 'NOT ok'}: scroll width {r['scrollWidth']}, "
                  f"{r['images']} images, not loaded {r['broken']}, past the window {r['cut']}")
    finally:
        shutil.rmtree(scratch)
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
