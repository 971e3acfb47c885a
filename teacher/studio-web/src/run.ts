// The run view: start the compiled program in simulation (lockstep, or paced at a
// chosen factor) as real processes through `fleet up`; watch it live from the
// fleet's own status (`fleet watch`, forwarded as server-sent events) — each
// robot's state and step, authorizations, waits, holds and faults, on lanes and
// in a log; inject faults from the page; then the result, the timeline on the
// robots' clock and the replay from the world's recording, sharing one time.

import { ApiError, get, post } from "./api";
import { btn, el, secs } from "./dom";
import { LiveLanes, Timeline, fromResult } from "./timeline";
import { ReplayView } from "./replay";
import { Replay, RunDetail, WatchLine } from "./types";

interface Setup {
  program: { path: string; hash: string; task: string };
  robots: { id: string; type: string; role: string }[];
  scenes: string[];
  default_scene: string | null;
  running: string | null;
}

interface LiveRobot {
  state: string | null;
  step: number | null;
  health: string;
  holding: boolean;
}

/** Per `state` line: when the watch saw it and when the page showed it (ms since the epoch). */
export const livePerf: { run: string; robot: string; state: string; watch_unix_ms: number; shown_unix_ms: number }[] = [];

function now_ms(): number {
  return performance.timeOrigin + performance.now();
}

function describe(l: WatchLine): string {
  const r = l.robot ?? "";
  switch (l.event) {
    case "state": return `${r} → ${l.state} (step ${Number(l.step ?? 0) + 1})`;
    case "step": return `${r} ${l.state}: step ${Number(l.step ?? 0) + 1}`;
    case "wait": return `${r} waits for the master's authorization of ${l.next ?? "its next state"}${l.after ? ` (after ${l.after})` : ""}`;
    case "done": return `${r} finished its program`;
    case "health": return `${r} is ${l.health}${l.was ? ` (was ${l.was})` : ""}`;
    case "holding": return `${r} ${l.holding ? "holds" : "moves again"}`;
    case "hold": return "the fleet holds";
    case "resume": return "the fleet resumes";
    case "fault": return `fault: ${l.fault}`;
    case "phase": return `phase ${l.phase}`;
    case "master": return l.answering ? "the master answers" : "the master does not answer";
    case "injected": return `injected from the page: ${JSON.stringify(l.fault)} — ${l.said ?? ""}`;
    case "end": return `the run ended (${l.by}${l.reason ? `: ${l.reason}` : ""})`;
    case "watching": return `watching run ${l.run} at ${l.endpoint}`;
    default: return l.event;
  }
}

export class RunView {
  readonly el: HTMLElement;
  private form = el("div", "run-form");
  private errorEl = el("p", "error cli-error");
  private live = el("div", "live");
  private robotsEl = el("table", "live-robots");
  private logEl = el("ol", "run-log");
  private resultEl = el("div", "run-result");
  private liveLanes: LiveLanes | null = null;
  private liveTimeline = new Timeline("live-timeline");
  private timeline = new Timeline("timeline");
  private replay = new ReplayView();
  private robots = new Map<string, LiveRobot>();
  private current: string | null = null;
  private setup: Setup | null = null;
  private liveTimer: number | undefined;

  constructor() {
    this.el = el("section", "run");
    this.el.id = "run";
    this.el.dataset.state = "idle";
    this.errorEl.id = "run-error";
    this.logEl.id = "run-log";
    this.resultEl.id = "run-result";
    this.robotsEl.id = "live-robots";
    const after = el("div", "after");
    after.append(this.resultEl, el("h3", undefined, "Timeline (robot time)"), this.timeline.el, el("h3", undefined, "Replay"), this.replay.el);
    after.id = "run-after";
    after.hidden = true;
    this.live.append(this.robotsEl, this.liveTimeline.el, el("h3", undefined, "What happened"), this.logEl);
    this.live.hidden = true;
    this.el.append(el("h2", undefined, "Run in simulation"), this.form, this.errorEl, this.live, after);
    this.timeline.onSeek = (t) => {
      this.replay.seek(t);
      this.timeline.setCursor(this.replay.time());
    };
    this.replay.onTime = (t) => this.timeline.setCursor(t);
  }

  /** Loads what a run can be started with. */
  async refresh(): Promise<void> {
    try {
      this.setup = await get<Setup>("/api/runs/setup");
    } catch (e) {
      this.setup = null;
      this.form.replaceChildren(el("p", "muted", e instanceof ApiError ? e.message : String(e)));
      return;
    }
    this.renderForm(this.setup);
    if (this.setup.running && this.current !== this.setup.running) void this.open(this.setup.running);
  }

  private renderForm(s: Setup): void {
    const field = (label: string, input: HTMLElement) => {
      const l = el("label", "field");
      l.append(el("span", undefined, label), input);
      return l;
    };
    const clock = el("select");
    clock.id = "run-clock";
    for (const [v, t] of [["lockstep", "lockstep (as fast as the agents answer)"], ["paced", "paced (lockstep, at most the factor × real time)"]]) {
      const o = el("option", undefined, t);
      o.value = v;
      clock.append(o);
    }
    const rtf = el("input");
    rtf.id = "run-rtf";
    rtf.type = "number";
    rtf.step = "any";
    rtf.value = "1";
    const restarts = el("input");
    restarts.id = "run-restarts";
    restarts.type = "number";
    restarts.value = "2";
    const onLoss = el("select");
    onLoss.id = "run-on-loss";
    for (const v of ["recover", "reassign", "restart", "abort"]) {
      const o = el("option", undefined, v);
      o.value = v;
      onLoss.append(o);
    }
    const scene = el("select");
    scene.id = "run-scene";
    for (const v of s.scenes) {
      const o = el("option", undefined, v);
      o.value = v;
      scene.append(o);
    }
    if (s.default_scene) scene.value = s.default_scene;
    const start = btn("", "Start", "start master, agents and world as processes (fleet up)", () => {
      void this.start({
        clock: clock.value,
        rtf: Number(rtf.value),
        restarts: Number(restarts.value),
        on_loss: onLoss.value,
        scene: scene.value,
      });
    });
    start.id = "btn-run-start";
    const stop = btn("", "Stop", "stop the fleet cleanly (fleet down)", () => void this.down());
    stop.id = "btn-run-down";
    this.form.replaceChildren(
      el("p", "muted", `program ${s.program.hash.slice(0, 12)} (${s.program.task}) for ${s.robots.map((r) => r.id).join(", ")}`),
      field("clock", clock),
      field("factor", rtf),
      field("agent restarts", restarts),
      field("on a lost robot", onLoss),
      field("scene", scene),
      start,
      stop,
    );
  }

  async start(body: Record<string, unknown>): Promise<void> {
    this.errorEl.textContent = "";
    this.el.dataset.state = "starting";
    try {
      const r = await post<{ id: string }>("/api/runs", body);
      await this.open(r.id);
    } catch (e) {
      this.el.dataset.state = "refused";
      this.errorEl.textContent = e instanceof ApiError ? e.message : String(e);
    }
  }

  private async down(): Promise<void> {
    if (!this.current) return;
    try {
      await post(`/api/runs/${encodeURIComponent(this.current)}/down`);
    } catch (e) {
      this.errorEl.textContent = e instanceof ApiError ? e.message : String(e);
    }
  }

  /** Shows run `id`: live while it runs, else its result and replay. */
  async open(id: string): Promise<void> {
    this.current = id;
    this.el.dataset.run = id;
    const d = await get<RunDetail>(`/api/runs/${encodeURIComponent(id)}`);
    if (this.current !== id) return;
    if (d.state === "running" || d.state === "starting") {
      this.startLive(d);
    } else {
      this.liveFrom(d);
      await this.showResult(d);
    }
  }

  private startLive(d: RunDetail): void {
    this.el.dataset.state = "running";
    this.liveFrom(d);
    window.clearInterval(this.liveTimer);
    const t0 = now_ms();
    const first = d.events.find((l) => l.unix_ms !== undefined);
    const base = first ? (first.unix_ms as number) / 1000 - (first.t_s ?? 0) : t0 / 1000;
    // Open spans grow with the wall clock between lines.
    this.liveTimer = window.setInterval(() => {
      if (!this.liveLanes) return;
      this.liveLanes.tick(now_ms() / 1000 - base);
      this.liveTimeline.draw(this.liveLanes.data);
    }, 250);
  }

  /** Rebuilds the live view from a run's lines so far. */
  private liveFrom(d: RunDetail): void {
    const robots = d.program?.robots.map((r) => r.id) ?? [];
    this.robots = new Map(robots.map((r) => [r, { state: null, step: null, health: "—", holding: false }]));
    this.liveLanes = new LiveLanes(robots);
    this.logEl.replaceChildren();
    this.live.hidden = false;
    (this.el.querySelector("#run-after") as HTMLElement).hidden = true;
    for (const l of d.events) this.take(l, false);
    this.renderRobots();
    this.liveTimeline.draw(this.liveLanes.data);
  }

  /** A line of the current run (from the server-sent events). */
  line(run: string, l: WatchLine): void {
    if (run !== this.current) return;
    this.take(l, true);
    this.renderRobots();
    if (this.liveLanes) this.liveTimeline.draw(this.liveLanes.data);
    if (l.event === "state") {
      const seen = { run, robot: String(l.robot), state: String(l.state), watch_unix_ms: Number(l.unix_ms ?? 0), shown_unix_ms: 0 };
      requestAnimationFrame(() => {
        seen.shown_unix_ms = now_ms();
        livePerf.push(seen);
      });
    }
  }

  private take(l: WatchLine, fresh: boolean): void {
    const r = l.robot ? this.robots.get(String(l.robot)) : undefined;
    if (r) {
      if (l.event === "state" || l.event === "step") {
        r.state = String(l.state);
        r.step = Number(l.step ?? 0);
      } else if (l.event === "wait") {
        r.state = null;
        r.step = null;
      } else if (l.event === "done") {
        r.state = "finished";
        r.step = null;
      } else if (l.event === "health") r.health = String(l.health);
      else if (l.event === "holding") r.holding = l.holding === true;
    }
    this.liveLanes?.add(l);
    if (l.event === "status") return;
    const li = el("li", `ev-${l.event}`, `${(l.t_s ?? 0).toFixed(2)} s  ${describe(l)}`);
    li.dataset.event = l.event;
    if (l.robot) li.dataset.robot = String(l.robot);
    if (l.state) li.dataset.state = String(l.state);
    if (fresh) li.classList.add("fresh");
    this.logEl.append(li);
    li.scrollIntoView?.({ block: "nearest" });
  }

  private renderRobots(): void {
    const t = this.robotsEl;
    t.replaceChildren();
    const head = el("tr");
    for (const h of ["robot", "state", "step", "health", "", "faults"]) head.append(el("th", undefined, h));
    t.append(head);
    const seconds = () => Number((document.getElementById("fault-seconds") as HTMLInputElement | null)?.value ?? 3);
    for (const [id, r] of this.robots) {
      const tr = el("tr", "live-robot");
      tr.dataset.robot = id;
      tr.dataset.health = r.health;
      const cells = [
        el("td", "live-id", id),
        el("td", "live-state", r.state ?? "waiting"),
        el("td", "live-step", r.step === null ? "" : String(r.step + 1)),
        el("td", "live-health", r.health),
        el("td", "live-holding", r.holding ? "holding" : ""),
      ];
      const f = el("td", "live-faults");
      f.append(
        btn("btn-kill", "kill", `SIGKILL ${id}'s agent`, () => void this.fault({ target: id, action: "kill" })),
        btn("btn-stop", "stop", `SIGSTOP ${id}'s agent for the seconds given`, () => void this.fault({ target: id, action: "stop", for_s: seconds() })),
        btn("btn-cut", "cut link", `cut ${id}'s link to the master for the seconds given`, () => void this.fault({ target: id, action: "cut", for_s: seconds() })),
      );
      tr.append(...cells, f);
      t.append(tr);
    }
    const tr = el("tr", "live-master");
    const secondsIn = el("input");
    secondsIn.id = "fault-seconds";
    secondsIn.type = "number";
    secondsIn.value = (document.getElementById("fault-seconds") as HTMLInputElement | null)?.value ?? "3";
    const km = btn("", "kill the master", "SIGKILL the master (it restarts from its journal if restarts are on)", () => void this.fault({ target: "master", action: "kill" }));
    km.id = "btn-kill-master";
    const td = el("td");
    td.colSpan = 6;
    td.append("seconds for stop and cut: ", secondsIn, " ", km);
    tr.append(td);
    t.append(tr);
  }

  private async fault(body: Record<string, unknown>): Promise<void> {
    if (!this.current) return;
    try {
      await post(`/api/runs/${encodeURIComponent(this.current)}/fault`, body);
    } catch (e) {
      this.errorEl.textContent = e instanceof ApiError ? e.message : String(e);
    }
  }

  /** The current run ended (or was refused). */
  async ended(run: string): Promise<void> {
    if (run !== this.current) return;
    window.clearInterval(this.liveTimer);
    const d = await get<RunDetail>(`/api/runs/${encodeURIComponent(run)}`);
    if (d.state === "refused") {
      this.el.dataset.state = "refused";
      this.errorEl.textContent = `the run did not start: ${d.refused}`;
      return;
    }
    await this.showResult(d);
  }

  private async showResult(d: RunDetail): Promise<void> {
    window.clearInterval(this.liveTimer);
    const after = this.el.querySelector("#run-after") as HTMLElement;
    after.hidden = false;
    const r = d.result;
    this.resultEl.replaceChildren();
    if (!r) {
      this.el.dataset.state = d.state;
      this.resultEl.append(el("p", "error", d.refused ? `refused: ${d.refused}` : "this run wrote no result"));
      return;
    }
    this.resultEl.dataset.success = String(r.success);
    const verdict = el("p", `verdict ${r.success ? "ok" : "bad"}`, `${r.success ? "Success" : "Failed"} — ${r.closed_reason}`);
    verdict.id = "run-verdict";
    // Why it failed: the condition that does not hold, when, and what each robot
    // was doing then.
    const why = el("p", "why", !r.success && r.why ? r.why : "");
    why.id = "run-why";
    why.hidden = r.success || !r.why;
    // The run's own program (a run reopened from the Runs tab may be of another
    // program than the one compiled now).
    const ran = el("p", "muted", `program ${(r.program_hash ?? "").slice(0, 12)} (${r.task?.name ?? "?"})`);
    ran.id = "run-program";
    const facts = el("p", "muted", `${secs(r.sim_time_s)} simulated, ${secs(r.wall_time_s)} wall; ${r.faults.length} fault(s), ${r.holds.filter((h) => "hold" in h).length} hold(s)`);
    this.resultEl.append(verdict, why, ran, facts);
    const faults = el("ul", "faults");
    for (const f of r.faults) faults.append(el("li", undefined, f));
    this.resultEl.append(faults);
    const order = d.program?.robots.map((x) => x.id) ?? r.robots.map((x) => x.id);
    this.timeline.draw(fromResult(r, order));
    this.el.dataset.state = "ended";
    if (d.replay) {
      try {
        this.replay.load(await get<Replay>(`/api/runs/${encodeURIComponent(d.id)}/replay`));
        this.timeline.setCursor(this.replay.time());
        this.replay.el.dataset.state = "ready";
      } catch (e) {
        this.replay.el.dataset.state = "error";
        this.replay.el.prepend(el("p", "error", e instanceof ApiError ? e.message : String(e)));
      }
    }
  }
}
