"""Helpers for driving the teaching studio's page in Debian's Chromium with
Playwright: launching the browser (never a downloaded one), waiting on page
conditions, reading the frame-coded video back from a canvas, positions on the
plots and lanes, and counting a scripted person's actions."""

import os
import re
import subprocess
import tempfile
import time
import tomllib

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--autoplay-policy=no-user-gesture-required",
]
WAIT_MS = 15000

# The video's frame code (teacher/src/synth/raster.rs): 24 bands of 24 px from x=32.
READ_FRAME_CODE = """async () => {
  const v = document.querySelector('#video');
  const t0 = performance.now();
  await new Promise((ok, fail) => {
    const look = () => {
      if (!v.seeking && v.readyState >= 2) ok();
      else if (performance.now() - t0 > 10000) fail(new Error('the video did not settle: seeking ' + v.seeking + ', readyState ' + v.readyState));
      else requestAnimationFrame(look);
    };
    look();
  });
  const c = document.createElement('canvas');
  c.width = v.videoWidth; c.height = v.videoHeight;
  const g = c.getContext('2d');
  g.drawImage(v, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let f = 0;
  for (let b = 0; b < 24; b++) {
    const x = 32 + b * 24 + 12, y = 16, i = (y * c.width + x) * 4;
    f = f * 2 + ((d[i] + d[i + 1] + d[i + 2]) / 3 >= 128 ? 1 : 0);
  }
  return f;
}"""

# Pixels drawn on each plot's canvas (uPlot's canvas is transparent where nothing is).
PLOT_PIXELS = """() => [...document.querySelectorAll('.plot')].map(p => {
  const c = p.querySelector('canvas');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++;
  return {hand: p.dataset.hand, kind: p.dataset.kind, pixels: n, points: Number(p.dataset.points || 0),
          asked: Number(p.dataset.asked || 0), width: p.querySelector('.u-over').getBoundingClientRect().width};
})"""


def launch(p, viewport=(1400, 1000)):
    ctx = p.chromium.launch_persistent_context(
        tempfile.mkdtemp(prefix="studio-chromium-"),
        executable_path="/usr/bin/chromium",
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": viewport[0], "height": viewport[1]},
    )
    ctx.set_default_timeout(WAIT_MS)
    page = ctx.pages[0] if ctx.pages else ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    console = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type == "error" else None)
    CONSOLE[id(page)] = console
    return ctx, page, errors


# The console errors of each page launch() made (a failed request shows there).
CONSOLE = {}

# A command-line flag in the page's words: `--states`, `--flipped`.
FLAG = re.compile(r"(^|[\s(`'\"])--[a-z][a-z-]+")


def assert_speaks_to_a_person(page, what):
    """Nothing in the console's errors (a 4xx on a normal load is one) and no
    command-line flag in the page's text: the page says what to do on the page."""
    console = CONSOLE.get(id(page), [])
    assert not console, f"{what}: errors in the console: {console}"
    # The equivalent command a view shows on purpose (`code.command`) is not a
    # message to the person.
    text = page.evaluate("""() => {
      const b = document.body.cloneNode(true);
      b.querySelectorAll('code.command').forEach(e => e.remove());
      return b.innerText || b.textContent;
    }""")
    m = FLAG.search(text)
    assert m is None, f"{what}: a command-line flag in the page: …{text[max(0, m.start() - 80):m.end() + 40]}…"



class Shots:
    def __init__(self, root, name):
        self.dir = os.path.join(root, name)
        os.makedirs(self.dir, exist_ok=True)
        self.n = 0

    def __call__(self, page, what):
        self.n += 1
        page.screenshot(path=os.path.join(self.dir, f"{self.n:02d}-{what}.png"), full_page=True)


def ready(page, url):
    page.goto(url)
    page.wait_for_selector("body[data-ready='1']")


def saved(page):
    page.wait_for_selector("#save-state[data-state='saved']")


def read_states(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def frame_times(d):
    with open(os.path.join(d, "frames.csv")) as f:
        next(f)
        return [float(line.split(",")[1]) for line in f if line.strip()]


def plot_x(page, hand, kind, t_ms):
    """Viewport x of time t on a plot, from its view and plotting area."""
    over = page.locator(f".plot[data-hand='{hand}'][data-kind='{kind}'] .u-over")
    over.scroll_into_view_if_needed()
    box = over.bounding_box()
    wrap = page.locator(f".plot[data-hand='{hand}'][data-kind='{kind}']")
    t0 = float(wrap.get_attribute("data-t0-ms"))
    t1 = float(wrap.get_attribute("data-t1-ms"))
    return box["x"] + (t_ms - t0) / (t1 - t0) * box["width"], box["y"] + box["height"] / 2


def lane_x(page, hand, t_ms):
    track = page.locator(f".lane-track[data-hand='{hand}']")
    track.scroll_into_view_if_needed()
    box = track.bounding_box()
    wrap = page.locator(".plot[data-hand='right'][data-kind='force']")
    t0 = float(wrap.get_attribute("data-t0-ms"))
    t1 = float(wrap.get_attribute("data-t1-ms"))
    return box["x"] + (t_ms - t0) / (t1 - t0) * box["width"], box["y"] + box["height"] / 2


def current_frame(page):
    return int(page.get_attribute("#frame-label", "data-frame"))


def teacher_json(teacher, args):
    r = subprocess.run([teacher, *args], capture_output=True, text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr


class Person:
    """Counts what a person does: each click, key press, drag or typed name is one action."""

    def __init__(self, page):
        self.page = page
        self.actions = []
        self.t0 = time.monotonic()

    def act(self, what, fn):
        self.actions.append(what)
        fn()

    def click(self, what, selector):
        self.act(what, lambda: self.page.click(selector))

    def seconds(self):
        return time.monotonic() - self.t0


def drag(page, x0, y, x1):
    page.mouse.move(x0, y)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, y, steps=4)
    page.mouse.move(x1, y, steps=4)
    page.mouse.up()


