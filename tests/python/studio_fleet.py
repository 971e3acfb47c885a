"""The teaching studio's part 2 in a real browser: mapping, compile, fleet runs
watched live, faults from the page, results and replays. Debian's Chromium
driven by Playwright, against a `teacher studio` that tests/tests/studio_fleet.rs
started (its runs go to --runs). Every wait is on a page condition with a
timeout; nothing sleeps to synchronise. The last line of stdout is JSON.

Subcommands:
  mapping   change a stop event's value: saved into the mapping file, equal to
            `teacher map --show`, in the compiled program; an invalid value shows
            the command line's message where it is; steps and behaviors added,
            reordered, removed; compile and see the net drawn and verified.
  run2      task 2 paced: a run that fails to start says why; live states arrive
            in order, the support robot first; success; the timeline; the replay
            scrubbed to a time where the scale is flipped; the run listed and
            reopened from the runs list.
  kill4     task 4 paced with restarts: kill an agent from the page, see the hold
            and the resume, live and on the timeline.
  bench     live latency (authorization to the page) and replay scrubbing.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from studio_page import Person, Shots, launch, ready

RUN_WAIT_MS = 180000


def cli(teacher, args):
    r = subprocess.run([teacher, *args], capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout, r.stderr


def demo_args(d):
    return [os.path.join(d, "glove.csv"), "--frames", os.path.join(d, "frames.csv"), "--states", os.path.join(d, "states.toml")]


def state_steps(show, name):
    """The step lines of state `name` in the text of `teacher map --show`."""
    lines = show.splitlines()
    at = next(i for i, l in enumerate(lines) if f'. "{name}" — ' in l)
    out = []
    for l in lines[at + 1:]:
        if not l.strip().startswith("step "):
            break
        out.append(l.strip())
    return out


def mapping_saved(page):
    page.wait_for_selector("#mapping-save[data-state='saved']")


def step_sel(robot, state, index):
    return f".map-state[data-robot='{robot}'][data-state='{state}'] .map-step[data-index='{index}']"


def pick_robot(page, robot):
    page.click(f".map-robot-tab[data-robot='{robot}']")
    page.wait_for_selector(f".map-state[data-robot='{robot}']")


def compile_in_page(page, person=None):
    if person:
        person.click("open the Compile tab", "#tab-compile")
        person.click("compile", "#btn-compile")
    else:
        page.click("#tab-compile")
        page.click("#btn-compile")
    page.wait_for_selector("#compile[data-state='ready']")
    machines = page.locator(".machine").evaluate_all(
        "els => els.map(m => [m.dataset.robot, [...m.querySelectorAll(':scope > ol > li')].map(li => li.dataset.state)])"
    )
    return {
        "hash": page.text_content("#compile-hash"),
        "verified": page.text_content("#compile-verified"),
        "summary": page.text_content("#compile-summary"),
        "machines": dict(machines),
    }


def start_run(page, person=None, clock="lockstep", rtf=None, restarts=None, scene=None):
    if person:
        person.click("open the Run tab", "#tab-run")
    else:
        page.click("#tab-run")
    page.wait_for_selector("#btn-run-start")
    page.select_option("#run-clock", clock)
    if rtf is not None:
        page.fill("#run-rtf", str(rtf))
    if restarts is not None:
        page.fill("#run-restarts", str(restarts))
    if scene is not None:
        page.select_option("#run-scene", scene)
    if person:
        person.click("start the run", "#btn-run-start")
    else:
        page.click("#btn-run-start")


def wait_ended(page):
    page.wait_for_selector("#run[data-state='ended']", timeout=RUN_WAIT_MS)
    page.wait_for_selector("#replay[data-state='ready']")
    return {
        "run": page.get_attribute("#run", "data-run"),
        "verdict": page.text_content("#run-verdict"),
        "success": page.get_attribute("#run-result", "data-success") == "true",
    }


def carry_on(page, shots, runs):
    """The scripted person after the states: the mapping's defaults accepted,
    compile, and a lockstep run to success."""
    person = Person(page)
    person.click("open the Mapping tab", "#tab-mapping")
    page.wait_for_selector("#mapping[data-state='ready']")
    assert page.locator("#mapping-problems li").count() == 0, page.locator("#mapping-problems").text_content()
    assert page.locator(".map-state.from-mapping_file").count() == 0, "the templates, as proposed"
    shots(page, "mapping")
    compiled = compile_in_page(page, person)
    shots(page, "compiled")
    start_run(page, person)
    end = wait_ended(page)
    shots(page, "run")
    assert end["success"], end
    run_dir = os.path.join(runs, end["run"])
    return {"actions": len(person.actions), "what": person.actions, "seconds": round(person.seconds(), 2), **compiled, **end, "dir": run_dir}


def mapping(a):
    d = a.dir
    mfile = os.path.join(d, "mapping.toml")
    show_args = ["map", *demo_args(d), "--mapping", mfile, "--show"]
    with_playwright(a, "mapping", lambda page, shots: mapping_steps(a, page, shots, d, mfile, show_args))


def mapping_steps(a, page, shots, d, mfile, show_args):
    out = {}
    ready(page, a.url + "#mapping")
    page.wait_for_selector("#mapping[data-state='ready']")
    pick_robot(page, "lift-1")
    shots(page, "opened")
    until = step_sel("lift-1", "grasp", 0) + " .map-until input[data-param='newtons']"
    assert abs(float(page.input_value(until)) - 44.1) < 1e-6
    page.fill(until, "30")
    mapping_saved(page)
    page.wait_for_selector(".map-state[data-state='grasp'].from-mapping_file")
    code, show, err = cli(a.teacher, show_args)
    assert code == 0, err
    page_show = page.text_content("#mapping-show")
    assert page_show == show, f"the page shows\n{page_show}\nteacher map --show prints\n{show}"
    assert "close_gripper 49 N until jaw_force ≥ 30 N" in show, show
    out["show_line"] = next(l.strip() for l in show.splitlines() if "≥ 30 N" in l)
    shots(page, "stop-event-changed")

    # A value the command line refuses: its message, where it is.
    force = step_sel("lift-1", "grasp", 0) + " .map-action[data-index='0'] input[data-param='force_n']"
    page.fill(force, "500")
    mapping_saved(page)
    page.wait_for_selector(step_sel("lift-1", "grasp", 0) + ".invalid")
    shown = page.text_content(step_sel("lift-1", "grasp", 0) + " .step-problem")
    code, _, err = cli(a.teacher, show_args)
    cli_error = err.strip().removeprefix("teacher: error: ")
    assert code != 0 and shown == cli_error, (shown, err)
    assert page.text_content("#mapping-show-error") == err.strip()
    assert "force_n = 500 N is outside (0, 49] N" in shown, shown
    out["inline_error"] = shown
    shots(page, "invalid-value")
    page.fill(force, "49")
    mapping_saved(page)
    page.wait_for_selector(step_sel("lift-1", "grasp", 0) + ".invalid", state="detached")

    # Add a step, move it first, add and remove a behavior, remove the step.
    block = ".map-state[data-robot='lift-1'][data-state='grasp']"
    page.click(block + " .btn-step-add")
    mapping_saved(page)
    page.click(step_sel("lift-1", "grasp", 1) + " .btn-step-up")
    mapping_saved(page)
    assert page.get_attribute(step_sel("lift-1", "grasp", 0) + " .map-action[data-index='0']", "data-behavior") == "wait"
    code, show, _ = cli(a.teacher, show_args)
    grasp = state_steps(show, "grasp")
    assert grasp[0].startswith("step 1: wait until 1000 ms passed") and grasp[1].startswith("step 2: close_gripper 49 N"), grasp
    page.click(step_sel("lift-1", "grasp", 0) + " .btn-action-add")
    mapping_saved(page)
    assert page.locator(step_sel("lift-1", "grasp", 0) + " .map-action").count() == 2
    page.click(step_sel("lift-1", "grasp", 0) + " .map-action[data-index='1'] .btn-action-remove")
    mapping_saved(page)
    page.click(step_sel("lift-1", "grasp", 0) + " .btn-step-remove")
    mapping_saved(page)
    code, show, _ = cli(a.teacher, show_args)
    assert page.text_content("#mapping-show") == show
    assert [l.split(":")[0] for l in state_steps(show, "grasp")] == ["step 1"], state_steps(show, "grasp")
    shots(page, "steps-edited")

    # Compile: the new value is in the program; the net is drawn and verified.
    c = compile_in_page(page)
    shots(page, "compiled")
    prog = os.path.join(d, "task.fleet")
    code, _, err = cli(a.teacher, ["inspect", prog, "--emit", "json", "--emit-out", os.path.join(d, "task.json")])
    assert code == 0, err
    with open(os.path.join(d, "task.json")) as f:
        program = json.load(f)
    lift = program["robots"].index(next(r for r in program["robots"] if r["id"] == "lift-1"))
    grasp_state = next(s for s in program["machines"][lift]["states"] if s["name"] == "grasp")
    assert grasp_state["steps"][0]["until"] == {"event": "force_above", "newtons": 30.0}, grasp_state["steps"]
    machine = page.text_content(".machine[data-robot='lift-1'] li[data-state='grasp']")
    assert "jaw_force ≥ 30 N" in machine, machine
    other = os.path.join(tempfile.mkdtemp(), "cli.fleet")
    code, line, err = cli(a.teacher, ["compile", *demo_args(d), "--mapping", mfile, "--out", other, "--name", os.path.basename(d)])
    assert code == 0, err
    assert line.strip().endswith(c["hash"]), (line, c["hash"])
    assert "net: " + c["verified"] + ";" in line, (line, c["verified"])
    titles = page.locator("#compile-svg svg g.node > title").all_text_contents()
    transitions = [t for t in titles if t.startswith("t") and t[1:].isdigit()]
    places = [t for t in titles if t.startswith("p") and t[1:].isdigit()]
    net = program["net"]
    assert len(transitions) == len(net["transitions"]) and len(places) == len(net["places"]), (len(transitions), len(places))
    out.update(c)
    out["net_drawn"] = {"places": len(places), "transitions": len(transitions)}
    return out


def with_playwright(a, name, body):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        ctx, page, errors = launch(p)
        shots = Shots(a.artifacts, name)
        out = body(page, shots)
        assert not errors, errors
        ctx.close()
    print(json.dumps(out))


def log_states(page):
    return page.locator("#run-log li[data-event='state']").evaluate_all(
        "els => els.map(e => [e.dataset.robot, e.dataset.state])"
    )


def run2(a):
    with_playwright(a, "run-task2", lambda page, shots: run2_steps(a, page, shots))


def run2_steps(a, page, shots):
    ready(page, a.url)
    order = compile_in_page(page)["machines"]
    # The wrong scene: the fleet refuses, and the page says why.
    start_run(page, scene="task1")
    page.wait_for_selector("#run[data-state='refused']")
    why = page.text_content("#run-error")
    assert "parallel-1" in why and "not in the scene" in why, why
    shots(page, "refused")
    start_run(page, clock="paced", rtf=2, scene="task2")
    page.wait_for_selector("#run[data-state='running']")
    page.wait_for_selector("#run-log li[data-event='state']", timeout=RUN_WAIT_MS)
    shots(page, "live")
    end = wait_ended(page)
    shots(page, "ended")
    seen = log_states(page)
    assert seen[0] == ["parallel-1", "support approach"], seen
    first_lift = next(i for i, s in enumerate(seen) if s[0] == "lift-1")
    assert ["parallel-1", "support"] in seen[:first_lift], f"lift-1 started before the support held: {seen}"
    for robot, states in order.items():
        assert [s for r, s in seen if r == robot] == states, (robot, seen)
    assert end["success"] and end["verdict"].startswith("Success"), end
    run_dir = os.path.join(a.runs, end["run"])
    with open(os.path.join(run_dir, "result.json")) as f:
        result = json.load(f)
    assert result["success"] is True
    bars = page.locator("#timeline .tl-state").count()
    assert bars == len(result["states"]), (bars, len(result["states"]))
    # Scrub to a time where the scale is flipped, read independently from the
    # world's MCAP (foxglove's reader): the page shows that tick's tilt.
    rows = world_ticks(os.path.join(run_dir, "world", "world.mcap"))
    assert int(page.get_attribute("#replay", "data-frames")) == len(rows)
    flipped_at = next(t for t, tilt in rows if tilt >= 170)
    k = min(range(len(rows)), key=lambda i: abs(rows[i][0] - (flipped_at + 0.5)))
    scrub_to(page, k)
    shown_t = float(page.get_attribute("#replay", "data-t"))
    tilt = float(page.get_attribute(".measure[data-key='tilt_deg']", "data-value"))
    assert abs(shown_t - rows[k][0]) < 1e-3 and abs(tilt - rows[k][1]) < 1e-3 and tilt > 90, (shown_t, tilt, rows[k])
    cursor = float(page.get_attribute("#timeline .tl-cursor", "data-t"))
    assert abs(cursor - shown_t) < 1e-6, (cursor, shown_t)
    shots(page, "replay-flipped")
    # The runs directory: this run and the refused one, each openable.
    page.click("#tab-runs")
    page.wait_for_selector(f"#runs-list tr[data-run='{end['run']}'][data-success='true']")
    assert page.locator("#runs-list tr[data-state='refused']").count() == 1
    shots(page, "runs")
    page.click(f"#runs-list tr[data-run='{end['run']}'] .open-run")
    page.wait_for_selector("#run[data-state='ended']")
    page.wait_for_selector("#replay[data-state='ready']")
    assert page.text_content("#run-verdict").startswith("Success")
    return {"run": end["run"], "states_seen": seen, "flipped_at_s": flipped_at, "scrubbed_to_s": shown_t, "tilt_deg": tilt, "refused": why}


def world_ticks(path):
    """(t_s, tilt_deg) of every /world message of the world's MCAP."""
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=["/world"]):
            m = json.loads(message.data)
            out.append((round(m["t_s"], 3), round(m["measures"]["tilt_deg"], 4)))
    return out


def scrub_to(page, k):
    """Drags the replay's slider from its start to tick k, as a person does."""
    n = int(page.get_attribute("#replay", "data-frames"))
    page.locator("#replay-slider").scroll_into_view_if_needed()
    box = page.locator("#replay-slider").bounding_box()
    # A range input's thumb travels the track less its own width (about 16 px).
    thumb = 16
    x_of = lambda i: box["x"] + thumb / 2 + (box["width"] - thumb) * i / (n - 1)
    y = box["y"] + box["height"] / 2
    page.mouse.move(x_of(0), y)
    page.mouse.down()
    page.mouse.move(x_of(k), y, steps=12)
    page.mouse.up()
    # The thumb's pixel grid may land a tick away: a key press lands exactly.
    for _ in range(10):
        cur = int(page.input_value("#replay-slider"))
        if cur == k:
            break
        page.focus("#replay-slider")
        page.keyboard.press("ArrowRight" if cur < k else "ArrowLeft")
    assert int(page.input_value("#replay-slider")) == k, (page.input_value("#replay-slider"), k)
    return k


def kill4(a):
    with_playwright(a, "kill-task4", lambda page, shots: kill4_steps(a, page, shots))


def kill4_steps(a, page, shots):
    ready(page, a.url)
    compile_in_page(page)
    start_run(page, clock="paced", rtf=a.rtf, restarts=2, scene="task4")
    page.wait_for_selector("#run[data-state='running']")
    # Kill lift-2 once it works on its first state.
    page.wait_for_selector("#run-log li[data-event='state'][data-robot='lift-2']", timeout=RUN_WAIT_MS)
    state = page.get_attribute("#run-log li[data-event='state'][data-robot='lift-2']", "data-state")
    page.click(".live-robot[data-robot='lift-2'] .btn-kill")
    page.wait_for_selector("#run-log li[data-event='injected']")
    page.wait_for_selector("#run-log li[data-event='hold']", timeout=30000)
    shots(page, "held")
    # The kill is lift-2's fault. (A start-up liveliness flap, README "Known limits",
    # may add a loss of another robot, held and resumed before the kill: the
    # order is checked from the injection on.)
    page.wait_for_selector("#run-log li[data-event='fault']:has-text('lift-2')", timeout=30000)
    fault = page.locator("#run-log li[data-event='fault']:has-text('lift-2')").first.text_content()
    assert "lift-2" in fault, fault
    page.wait_for_function(
        """() => { const ev = [...document.querySelectorAll('#run-log li')].map(e => e.dataset.event);
                   const i = ev.indexOf('injected'); const h = ev.indexOf('hold', i);
                   return i >= 0 && h > i && ev.indexOf('resume', h) > h; }""",
        timeout=60000,
    )
    shots(page, "resumed")
    events = page.locator("#run-log li").evaluate_all("els => els.map(e => e.dataset.event)")
    i = events.index("injected")
    h = events.index("hold", i)
    assert i < h < events.index("resume", h), events
    page.wait_for_selector("#run[data-state='ended']", timeout=RUN_WAIT_MS)
    page.wait_for_selector("#replay[data-state='ready']")
    shots(page, "ended")
    holds = page.locator("#timeline .tl-hold").count()
    assert holds >= 1, "the hold is on the timeline"
    run = page.get_attribute("#run", "data-run")
    return {"run": run, "killed_in": state, "fault": fault, "verdict": page.text_content("#run-verdict"), "holds_drawn": holds}


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


def bench(a):
    with_playwright(a, "bench-fleet", lambda page, shots: bench_steps(a, page, shots))


SCRUB_IN_PAGE = """async () => {
  const s = document.querySelector('#replay-slider');
  const n = Number(s.max) + 1;
  const deltas = [];
  let last = performance.now();
  for (let i = 0; i < n; i++) {
    await new Promise(r => requestAnimationFrame(r));
    const now = performance.now();
    deltas.push(now - last);
    last = now;
    s.value = String(i);
    s.dispatchEvent(new Event('input'));
  }
  return deltas;
}"""


def bench_steps(a, page, shots):
    ready(page, a.url)
    compile_in_page(page)
    runs = []
    for _ in range(a.repeat):
        start_run(page, clock="paced", rtf=1, scene="task2")
        runs.append(wait_ended(page)["run"])
    live = page.evaluate("() => window.__studioPerf.live")
    # A person's scrub: pointer moves along the slider (each one drawn).
    page.evaluate("() => { window.__studioPerf.scrub.draw_ms.length = 0; window.__studioPerf.scrub.frame_ms.length = 0; }")
    n = int(page.get_attribute("#replay", "data-frames"))
    page.locator("#replay-slider").scroll_into_view_if_needed()
    box = page.locator("#replay-slider").bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 2, y)
    page.mouse.down()
    moves = 240
    for k in range(moves):
        page.mouse.move(box["x"] + 2 + (box["width"] - 4) * (k + 1) / moves, y)
    page.mouse.up()
    scrub = page.evaluate("() => window.__studioPerf.scrub")
    # Every tick of the run, one per frame, from the start to the end.
    deltas = page.evaluate(SCRUB_IN_PAGE)[1:]
    shots(page, "scrubbed")
    return {"runs": runs, "live": live, "frames": n, "scrub_moves": moves,
            "scrub_draw_ms_p50": pct(scrub["draw_ms"], 0.5), "scrub_draw_ms_p95": pct(scrub["draw_ms"], 0.95),
            "scrub_redraws": len(scrub["draw_ms"]),
            "tick_per_frame_ms_p50": pct(deltas, 0.5), "tick_per_frame_ms_p95": pct(deltas, 0.95),
            "ticks_in_s": sum(deltas) / 1000}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("command", choices=["mapping", "run2", "kill4", "bench"])
    ap.add_argument("--url", required=True)
    ap.add_argument("--dir", default="")
    ap.add_argument("--runs", default="")
    ap.add_argument("--rtf", default="2")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--teacher", default="teacher")
    ap.add_argument("--artifacts", default=tempfile.gettempdir())
    a = ap.parse_args()
    {"mapping": mapping, "run2": run2, "kill4": kill4, "bench": bench}[a.command](a)


if __name__ == "__main__":
    sys.exit(main())
