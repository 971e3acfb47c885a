"""The teaching studio in a real browser: Debian's Chromium driven by Playwright.

Run by tests/tests/studio.rs against a `teacher studio` it started. Every wait is
on a page condition with a timeout; nothing sleeps to synchronise. Screenshots of
each step go to --artifacts. The last line of stdout is a JSON summary.

Subcommands:
  teach     one paper task: plots drawn, seek/step read back from the frame-coded
            video, a boundary drag saved, the questions answered into the file,
            the page's explanation equal to `teacher explain --json`; and a
            scripted person who teaches the task from the proposals, counting
            actions and time, to a file that compiles to the Table 5 decision,
            then (with --runs) accepts the mapping's defaults, compiles and runs
            the fleet to success (studio_fleet.carry_on).
  edit      the editing keys, live validation with the CLI's message, marks
            made while the video plays.
  notexec   a task the catalog cannot execute: the failed rule in the verdict and
            the explanation; zoom and pan move every plot together.
  conflict  a change to the states file on disk is offered, never overwritten.
  badfile   bad files on disk show the command line's error text in the page.
  drop      dropped files open as a new demonstration; the recent list shows it.
  bench     first render and boundary-drag redraw on a long demonstration.
"""

import argparse
import json
import os
import sys
import tempfile
import time

from playwright.sync_api import expect, sync_playwright

from studio_fleet import carry_on
from studio_page import (
    PLOT_PIXELS,
    READ_FRAME_CODE,
    Person,
    Shots,
    assert_speaks_to_a_person,
    current_frame,
    drag,
    frame_times,
    lane_x,
    launch,
    plot_x,
    read_states,
    ready,
    saved,
    teacher_json,
)


def check_seek(page, shots, frames, result):
    """Click a plot at a time; the page's frame and the video's frame code agree."""
    span = frames[-1] - frames[0]
    for frac in (0.37, 0.81):
        t = frames[0] + frac * span
        x, y = plot_x(page, "right", "force", t)
        page.mouse.click(x, y)
        page.wait_for_function("() => document.querySelector('#frame-label').dataset.frame !== undefined")
        k = current_frame(page)
        nearest = min(range(len(frames)), key=lambda i: abs(frames[i] - t))
        assert abs(k - nearest) <= 1, f"clicked at {t:.0f} ms: page shows frame {k}, nearest is {nearest}"
        code = page.evaluate(READ_FRAME_CODE)
        assert code == k, f"seek to frame {k}: the video shows frame {code}"
        result.setdefault("seeks", []).append({"t_ms": round(t), "frame": k, "video_frame": code})
    page.keyboard.press("ArrowRight")
    page.wait_for_selector(f"#frame-label[data-frame='{k + 1}']")
    code = page.evaluate(READ_FRAME_CODE)
    assert code == k + 1, f"one frame on from {k}: the video shows {code}"
    page.click("#btn-prev")
    page.wait_for_selector(f"#frame-label[data-frame='{k}']")
    code = page.evaluate(READ_FRAME_CODE)
    assert code == k, f"one frame back to {k}: the video shows {code}"
    result["steps"] = {"from": k, "video_after_step": k + 1}
    shots(page, "seeked")


def check_plots(page, result):
    page.wait_for_function("() => [...document.querySelectorAll('.plot')].every(p => p.dataset.drawn === '1')")
    plots = page.evaluate(PLOT_PIXELS)
    assert len(plots) == 6, plots
    for p in plots:
        assert p["points"] > 10 and p["pixels"] > 2000, f"plot {p} drew nothing"
        # From the first paint, two points per pixel column as drawn, not a guess.
        assert p["asked"] >= 1.9 * p["width"] > 0, f"plot {p} was fetched for another width"
    result["plots"] = plots


def check_drag_saves(page, d, frames, result):
    """Drag the end of the first right-hand state; the file changes; undo restores it."""
    path = os.path.join(d, "states.toml")
    before = read_states(path)
    bar = page.locator(".state[data-hand='right']").first
    end = float(bar.get_attribute("data-end-ms"))
    box = page.locator(".state[data-hand='right'] .handle.end").first.bounding_box()
    x0, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    target = end - 300.0
    x1, _ = lane_x(page, "right", target)
    drag(page, x0, y, x1)
    page.wait_for_function(
        "([e]) => document.querySelector('#save-state').dataset.state === 'saved' && "
        "Number(document.querySelector(\".state[data-hand='right']\").dataset.endMs) !== e",
        arg=[end],
    )
    after = read_states(path)
    right = [s for s in after["states"] if s["hand"] == "right"]
    moved = right[0]["end_ms"]
    assert moved != end and abs(moved - target) < 80, f"dragged {end} toward {target}: the file has {moved}"
    assert min(abs(moved - f) for f in frames) < 0.01, f"{moved} is not a frame time"
    assert right[1]["start_ms"] == moved, "the neighbour sharing the boundary followed"
    result["drag"] = {"from_ms": end, "to_ms": moved}
    page.keyboard.press("Control+z")
    page.wait_for_function(
        "([e]) => Number(document.querySelector(\".state[data-hand='right']\").dataset.endMs) === e", arg=[end]
    )
    saved(page)
    assert read_states(path)["states"] == before["states"], "undo restored the file"


def teach(a):
    d, teacher = a.dir, a.teacher
    frames = frame_times(d)
    truth = {"flipped": a.flipped == "yes", "slipped": a.slipped == "yes"}
    result = {"task": a.task}
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, a.task)
        t_open = time.monotonic()
        ready(page, a.url)
        result["first_render_s"] = round(time.monotonic() - t_open, 3)
        shots(page, "opened")
        check_plots(page, result)
        assert_speaks_to_a_person(page, "a normal load")
        check_seek(page, shots, frames, result)
        assert page.locator(".state").count() == 0, "no states before the proposal"
        assert page.locator("#questions").is_hidden(), "no questions before there are states"

        person = Person(page)
        person.click("propose states", "#btn-propose")
        page.wait_for_selector(".state")
        saved(page)
        shots(page, "proposed")
        questions = page.locator("#questions .question")
        expect(questions).to_have_count(2)
        assert os.path.isfile(os.path.join(d, "states.toml")), "the proposal was saved"
        unanswered = read_states(os.path.join(d, "states.toml"))
        assert "flipped" not in unanswered and "slipped" not in unanswered

        # Teach once: the proposal as it is, no correction (the robots end holding
        # what the demonstrator let go of after the task; the decision and the run
        # come from the proposal alone).
        for q in ("flipped", "slipped"):
            answer = "yes" if truth[q] else "no"
            person.click(f"answer {q} {answer}", f"#questions [data-question='{q}'] [data-answer='{answer}']")
            saved(page)
        page.wait_for_selector("#questions", state="hidden")
        page.wait_for_selector("#verdict.ok")
        verdict = page.text_content("#verdict")
        assert_speaks_to_a_person(page, "taught")
        result["person"] = {"actions": len(person.actions), "what": person.actions, "seconds": round(person.seconds(), 2)}
        assert len(person.actions) == 3, f"propose and the two answers, nothing else: {person.actions}"

        shots(page, "taught")
        check_drag_saves(page, d, frames, result)
        states = read_states(os.path.join(d, "states.toml"))
        assert states["flipped"] == truth["flipped"] and states["slipped"] == truth["slipped"], states

        page.click("#tab-explain")
        page.wait_for_selector("#explain[data-state='ready']")
        shots(page, "explanation")
        page_json = json.loads(page.text_content("#explain-json"))
        args = [os.path.join(d, "glove.csv"), "--frames", os.path.join(d, "frames.csv"), "--states", os.path.join(d, "states.toml")]
        code, out, err = teacher_json(teacher, ["explain", *args, "--json"])
        assert code == 0, err
        cli = json.loads(out)
        assert page_json == cli, "the page's explanation differs from teacher explain --json"
        assert verdict.endswith(cli["table5"]["decision"]), verdict
        # A rule's time is a link that seeks there.
        link = page.locator("#explain a.seek").first
        t_link = float(link.get_attribute("data-t-ms"))
        link.click()
        page.wait_for_selector("#teach:not([hidden])")
        k = current_frame(page)
        assert abs(frames[k] - t_link) <= 34, f"link to {t_link} ms showed frame {k} at {frames[k]}"
        code, out, err = teacher_json(teacher, ["compile", *args, "--out", os.path.join(d, "taught.fleet")])
        assert code == 0, f"the taught states do not compile: {err}"
        result["decision"] = cli["table5"]["decision"]
        result["compiled"] = out.strip()
        if a.runs:
            # On from the states: the mapping's defaults, compile, a run to success.
            fleet = carry_on(page, shots, a.runs)
            result["fleet"] = fleet
            result["person"]["total"] = {
                "actions": result["person"]["actions"] + fleet["actions"],
                "seconds": round(result["person"]["seconds"] + fleet["seconds"], 2),
            }
        assert not errors, errors
        ctx.close()
    print(json.dumps(result))


def right_states(path, hand="right"):
    return [x for x in read_states(path)["states"] if x["hand"] == hand]


def edit(a):
    """The editing tools by key: split, merge, delete, undo/redo, add and rename,
    live validation with the command line's message, and marking while playing."""
    path = os.path.join(a.dir, "states.toml")
    frames = frame_times(a.dir)
    args = [os.path.join(a.dir, "glove.csv"), "--frames", os.path.join(a.dir, "frames.csv"), "--states", path]
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, "edit")
        ready(page, a.url)
        assert page.locator("#questions").is_hidden(), "the answers are in the file: no questions"
        before = right_states(path)
        first = page.locator(".state[data-hand='right']").first
        s0, e0 = float(first.get_attribute("data-start-ms")), float(first.get_attribute("data-end-ms"))
        x, y = plot_x(page, "right", "force", (s0 + e0) / 2)
        page.mouse.click(x, y)
        cut = frames[current_frame(page)]
        first.click()
        page.keyboard.press("s")
        page.wait_for_function("([n]) => document.querySelectorAll(\".state[data-hand='right']\").length === n", arg=[len(before) + 1])
        saved(page)
        now = right_states(path)
        assert now[0]["end_ms"] == cut and now[1]["start_ms"] == cut, (cut, now[:2])
        page.keyboard.press("m")
        saved(page)
        assert right_states(path) == before, "merge undid the split"
        page.keyboard.press("Delete")
        saved(page)
        assert right_states(path) == before[1:], "deleted"
        page.keyboard.press("Control+z")
        saved(page)
        assert right_states(path) == before, "undo"
        page.keyboard.press("Control+Shift+z")
        saved(page)
        assert right_states(path) == before[1:], "redo"
        page.click("#btn-undo")
        saved(page)
        assert right_states(path) == before
        # Double-click renames; Escape leaves the name as it was.
        page.dblclick(".state[data-hand='right'] >> nth=1")
        page.wait_for_selector("#rename-input:visible")
        page.press("#rename-input", "Escape")
        page.wait_for_selector("#rename-input", state="hidden")

        # A state on the left hand, which never touches anything in task 1.
        page.keyboard.press("h")
        x, y = plot_x(page, "left", "force", 1500.0)
        page.mouse.click(x, y)
        near = min(range(len(frames)), key=lambda i: abs(frames[i] - 1500.0))
        page.wait_for_function("([k]) => Math.abs(Number(document.querySelector('#frame-label').dataset.frame) - k) <= 1", arg=[near])
        page.keyboard.press("a")
        page.wait_for_selector("#rename-input:visible")
        page.fill("#rename-input", "touch")
        page.press("#rename-input", "Enter")
        page.wait_for_selector(".state[data-hand='left'][data-name='touch'].invalid")
        saved(page)
        title = page.get_attribute(".state[data-hand='left'][data-name='touch']", "title")
        problems = page.locator("#problems li").all_text_contents()
        code, _, err = teacher_json(a.teacher, ["explain", *args, "--json"])
        assert code != 0 and title in err and title in problems and "no force applied" in title, (title, problems, err)
        shots(page, "invalid")
        page.keyboard.press("Delete")
        page.wait_for_selector(".state.invalid", state="detached")
        saved(page)

        # Marking a state while the video plays.
        page.keyboard.press("h")
        x, y = plot_x(page, "right", "force", 500.0)
        page.mouse.click(x, y)
        k0 = current_frame(page)
        page.keyboard.press(" ")
        page.wait_for_function("([k]) => Number(document.querySelector('#frame-label').dataset.frame) >= k", arg=[k0 + 10])
        page.keyboard.press("[")
        page.wait_for_function("([k]) => Number(document.querySelector('#frame-label').dataset.frame) >= k", arg=[k0 + 25])
        page.keyboard.press("]")
        page.keyboard.press(" ")
        page.wait_for_selector("body[data-playing='0']")
        saved(page)
        marked = [x for x in right_states(path) if x["name"] == "new state"]
        assert len(marked) == 1, right_states(path)
        m = marked[0]
        assert m["start_ms"] in frames and m["end_ms"] in frames and m["end_ms"] - m["start_ms"] >= 10 * 1000 / 30, m
        shots(page, "marked")
        assert not errors, errors
        ctx.close()
    print(json.dumps({"marked": m}))


def notexec(a):
    """A task the catalog cannot execute: the verdict and the explanation say which
    rule failed and why, and the page's answer is still teacher explain's."""
    path = os.path.join(a.dir, "states.toml")
    args = [os.path.join(a.dir, "glove.csv"), "--frames", os.path.join(a.dir, "frames.csv"), "--states", path]
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, "not-executable")
        ready(page, a.url)
        page.wait_for_selector("#verdict.bad")
        verdict = page.text_content("#verdict")
        # Zoom and pan move every plot and the lanes together; 0 fits again.
        wrap = ".plot[data-hand='right'][data-kind='force']"
        width = lambda: float(page.get_attribute(wrap, "data-t1-ms")) - float(page.get_attribute(wrap, "data-t0-ms"))
        full = width()
        page.keyboard.press("+")
        assert abs(width() - full / 2) < 1, (width(), full)
        t0 = float(page.get_attribute(wrap, "data-t0-ms"))
        box = page.locator(wrap + " .u-over").bounding_box()
        drag(page, box["x"] + box["width"] * 0.6, box["y"] + box["height"] / 2, box["x"] + box["width"] * 0.3)
        assert float(page.get_attribute(wrap, "data-t0-ms")) > t0, "dragging left pans on in time"
        assert page.get_attribute(".plot[data-hand='left'][data-kind='accel']", "data-t0-ms") == page.get_attribute(wrap, "data-t0-ms")
        page.keyboard.press("0")
        assert abs(width() - full) < 1
        page.click("#tab-explain")
        page.wait_for_selector("#explain[data-state='ready']")
        box = page.text_content("#not-executable")
        shots(page, "explanation")
        code, out, _ = teacher_json(a.teacher, ["explain", *args, "--catalog", a.catalog, "--json"])
        assert code == 3, f"teacher explain exits 3 for a task it cannot execute, not {code}"
        cli = json.loads(out)
        assert json.loads(page.text_content("#explain-json")) == cli
        want = f"rule {cli['failed_rule']}"
        assert want in verdict and want in box and cli["failure"] in box, (verdict, box, cli["failure"])
        assert not errors, errors
        ctx.close()
    print(json.dumps({"failed_rule": cli["failed_rule"], "failure": cli["failure"]}))


def conflict(a):
    path = os.path.join(a.dir, "states.toml")
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, "conflict")
        ready(page, a.url)
        page.click(".state[data-hand='right'] >> nth=0")
        page.click("#btn-rename")
        page.fill("#rename-input", "reach")
        page.press("#rename-input", "Enter")
        saved(page)
        assert read_states(path)["states"][0]["name"] == "reach"
        theirs = "flipped = false\nslipped = false\n\n[[states]]\nhand = \"right\"\nname = \"theirs\"\nstart_ms = 3500\nend_ms = 4700\n"
        with open(path + ".tmp", "w") as f:
            f.write(theirs)
        os.replace(path + ".tmp", path)
        page.wait_for_selector("#banner-conflict")
        shots(page, "offered")
        # An edit now is kept in the page, not written over their file.
        page.click("#btn-undo")
        page.wait_for_selector("#save-state[data-state='conflict']")
        with open(path) as f:
            assert f.read() == theirs, "their file was overwritten"
        page.click("#btn-take-theirs")
        page.wait_for_selector(".state[data-name='theirs']")
        expect(page.locator(".state")).to_have_count(1)
        shots(page, "loaded-theirs")
        # Mine is one undo away; keeping it saves over theirs, deliberately.
        page.click("#btn-undo")
        saved(page)
        names = [s["name"] for s in read_states(path)["states"]]
        assert "theirs" not in names and len(names) > 1, names
        assert not errors, errors
        ctx.close()
    print(json.dumps({"conflict": "ok"}))


def badfile(a):
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, "badfile")
        ready(page, a.url)
        page.wait_for_selector("#open-error")
        text = page.text_content("#open-error")
        assert a.expect in text, f"{a.expect!r} not in {text!r}"
        shots(page, "bad-glove")
        if a.good:
            page.fill("#open-path", a.good)
            page.click("#open button")
            page.wait_for_function("([p]) => document.querySelector('#demo-path')?.textContent === p", arg=[a.good])
            page.wait_for_selector("body[data-ready='1']")
            page.wait_for_selector("#banner-file-error")
            banner = page.text_content("#banner-file-error")
            assert a.expect_states in banner, f"{a.expect_states!r} not in {banner!r}"
            shots(page, "bad-states")
        assert not errors, errors
        ctx.close()
    print(json.dumps({"badfile": "ok"}))


def drop(a):
    files = {}
    for name in ("glove.csv", "frames.csv"):
        with open(os.path.join(a.dir, name), "rb") as f:
            files["dropped-" + name] = list(f.read())
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, "drop")
        ready(page, a.url + "#open")
        page.evaluate(
            """(files) => {
              const dt = new DataTransfer();
              for (const [name, bytes] of Object.entries(files)) dt.items.add(new File([new Uint8Array(bytes)], name));
              const z = document.querySelector('#drop-zone');
              z.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
            }""",
            files,
        )
        page.wait_for_function("() => document.querySelector('#demo-path')?.textContent.includes('/dropped/drop-')")
        page.wait_for_selector("body[data-ready='1']")
        dropped = page.text_content("#demo-path")
        shots(page, "opened-dropped")
        page.click("#tab-open")
        page.wait_for_selector("#recent li button")
        recent = page.locator("#recent li button").all_text_contents()
        assert recent[0] == dropped and a.dir.rstrip("/") in recent, recent
        shots(page, "recent")
        assert not errors, errors
        ctx.close()
    print(json.dumps({"dropped": dropped, "recent": recent}))


def bench(a):
    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        runs = []
        for _ in range(3):
            page.goto(a.url)
            page.wait_for_selector("body[data-ready='1']", timeout=60000)
            runs.append(page.evaluate("window.__studioPerf.firstRender_ms"))
        # Zoom to a minute so the bars are wide, then drag a boundary in 60 steps.
        page.evaluate("() => { window.__studioPerf.drag.frames.length = 0; window.__studioPerf.drag.handler.length = 0; }")
        for _ in range(6):
            page.click("#btn-zoom-in")
        page.wait_for_selector(".state[data-hand='right'] .handle.end")
        h = page.locator(".state[data-hand='right'] .handle.end").first.bounding_box()
        x0, y = h["x"] + h["width"] / 2, h["y"] + h["height"] / 2
        page.mouse.move(x0, y)
        page.mouse.down()
        for k in range(60):
            page.mouse.move(x0 - 1 - k * 0.5, y)
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => r()))")
        page.mouse.up()
        perf = page.evaluate("window.__studioPerf.drag")
        # Views: zoom out step by step to the whole hour, then pan a 10-minute window
        # across it by dragging the plot; each view's fetch-to-redrawn time is kept.
        page.evaluate("() => { window.__studioPerf.views.length = 0; }")
        for _ in range(8):
            page.click("#btn-zoom-out")
            page.wait_for_function("() => [...document.querySelectorAll('.plot')].every(p => p.dataset.drawn === '1')")
        for _ in range(3):
            page.click("#btn-zoom-in")
        over = page.locator(".plot[data-hand='right'][data-kind='force'] .u-over").bounding_box()
        px, py = over["x"] + over["width"] * 0.8, over["y"] + over["height"] / 2
        page.mouse.move(px, py)
        page.mouse.down()
        for k in range(20):
            page.mouse.move(px - (k + 1) * over["width"] * 0.03, py)
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r())))")
        page.mouse.up()
        page.wait_for_function("() => [...document.querySelectorAll('.plot')].every(p => p.dataset.drawn === '1')")
        views = page.evaluate("window.__studioPerf.views")
        assert not errors, errors
        ctx.close()

    def pct(v, q):
        v = sorted(v)
        return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")

    out = {
        "first_render_ms": runs,
        "drag_moves": len(perf["frames"]),
        "drag_handler_ms_p50": pct(perf["handler"], 0.5),
        "drag_handler_ms_max": max(perf["handler"]) if perf["handler"] else None,
        "drag_to_frame_ms_p50": pct(perf["frames"], 0.5),
        "drag_to_frame_ms_p95": pct(perf["frames"], 0.95),
        "views_redrawn": len(views),
        "view_fetch_to_redrawn_ms_p50": pct(views, 0.5),
        "view_fetch_to_redrawn_ms_p95": pct(views, 0.95),
    }
    print(json.dumps(out))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("command", choices=["teach", "edit", "notexec", "conflict", "badfile", "drop", "bench"])
    ap.add_argument("--url", required=True)
    ap.add_argument("--dir", default="")
    ap.add_argument("--teacher", default="teacher")
    ap.add_argument("--task", default="")
    ap.add_argument("--flipped", default="no")
    ap.add_argument("--slipped", default="no")
    ap.add_argument("--artifacts", default=tempfile.gettempdir())
    ap.add_argument("--expect", default="")
    ap.add_argument("--good", default="")
    ap.add_argument("--expect-states", default="")
    ap.add_argument("--catalog", default="")
    ap.add_argument("--runs", default="")
    a = ap.parse_args()
    {"teach": teach, "edit": edit, "notexec": notexec, "conflict": conflict, "badfile": badfile, "drop": drop, "bench": bench}[a.command](a)


if __name__ == "__main__":
    sys.exit(main())
