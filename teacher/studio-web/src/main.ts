// The studio's page: a header with the open demonstration and its save state,
// and views as tabs: Teach, Explanation (part 1), Mapping, Compile, Run, Runs
// (part 2) and Open. One stream of server-sent events feeds them all.

import "uplot/dist/uPlot.min.css";
import "./style.css";
import { get } from "./api";
import { Clock } from "./clock";
import { Editor } from "./editor";
import { ExplainView } from "./explain";
import { dragPerf } from "./lanes";
import { viewPerf } from "./plots";
import { CompileView } from "./compile";
import { MappingView } from "./mapping";
import { OpenView } from "./open";
import { scrubPerf } from "./replay";
import { RunView, livePerf } from "./run";
import { RunsView } from "./runs";
import { TeachView } from "./teach";
import { StatesView, Summary, WatchLine } from "./types";

/** One tab of the page. */
interface View {
  id: string;
  title: string;
  el: HTMLElement;
  /** Called each time the tab is shown. */
  shown?: () => void;
}

declare global {
  interface Window {
    /** The page's own timings (first render), read by the benchmark. */
    __studioPerf?: {
      firstRender_ms?: number;
      drag?: typeof dragPerf;
      views?: number[];
      live?: typeof livePerf;
      scrub?: typeof scrubPerf;
    };
  }
}

function showTab(views: View[], id: string): void {
  const v = views.find((x) => x.id === id) ?? views[0];
  for (const x of views) {
    x.el.hidden = x !== v;
    document.getElementById(`tab-${x.id}`)?.classList.toggle("on", x === v);
  }
  document.body.dataset.view = v.id;
  v.shown?.();
}

function header(summary: Summary, views: View[]): HTMLElement {
  const h = document.createElement("header");
  const title = document.createElement("h1");
  title.textContent = "manyhands studio";
  const path = document.createElement("span");
  path.className = "demo-path";
  path.id = "demo-path";
  path.textContent = summary.open ? summary.path ?? "" : "no demonstration open";
  const tabs = document.createElement("nav");
  for (const v of views) {
    const a = document.createElement("a");
    a.id = `tab-${v.id}`;
    a.href = `#${v.id}`;
    a.textContent = v.title;
    tabs.append(a);
  }
  const save = document.createElement("span");
  save.id = "save-state";
  save.className = "save-state";
  h.append(title, tabs, path, save);
  return h;
}

async function start(): Promise<void> {
  const root = document.getElementById("app");
  if (!root) return;
  const summary = await get<Summary>("/api/demo");
  const reload = () => location.reload();
  const open = new OpenView(summary, reload);
  const views: View[] = [];
  let teach: TeachView | null = null;
  let explain: ExplainView | null = null;
  if (summary.open && summary.span_ms) {
    const frames = await get<{ t_ms: number[] }>("/api/demo/frames");
    const clock = new Clock(frames.t_ms, summary.span_ms);
    const editor = new Editor();
    editor.load(await get<StatesView>("/api/states"));
    explain = new ExplainView(clock);
    // Before there are states and answers, the page says what to do on it rather
    // than asking the server for what it cannot give yet.
    explain.pending = () => {
      if (editor.states.states.length === 0)
        return "No states yet: press “Propose states” on the Teach tab (or mark them on the lanes), then correct them.";
      if (editor.unanswered.length)
        return "Answer the two questions on the Teach tab to see the decision.";
      return null;
    };
    teach = new TeachView(summary, clock, editor, explain);
    const ex = explain;
    views.push({ id: "teach", title: "Teach", el: teach.el });
    views.push({ id: "explain", title: "Explanation", el: explain.el, shown: () => void ex.refresh() });
    const mapping = new MappingView();
    const compile = new CompileView();
    views.push({ id: "mapping", title: "Mapping", el: mapping.el, shown: () => void mapping.refresh() });
    views.push({ id: "compile", title: "Compile", el: compile.el, shown: () => void compile.refresh() });
  }
  const run = new RunView();
  const runs = new RunsView((id) => {
    location.hash = "run";
    void run.open(id);
  });
  views.push({ id: "run", title: "Run", el: run.el, shown: () => void run.refresh() });
  views.push({ id: "runs", title: "Runs", el: runs.el, shown: () => void runs.refresh() });
  views.push({ id: "open", title: "Open", el: open.el });
  root.replaceChildren(header(summary, views), ...views.map((v) => v.el));
  // With nothing open the page opens on Open.
  const route = () => showTab(views, location.hash.slice(1) || (summary.open ? views[0].id : "open"));
  window.addEventListener("hashchange", route);
  route();
  const events = new EventSource("/api/events");
  events.addEventListener("fleet", (e) => {
    const v = JSON.parse((e as MessageEvent).data) as { run: string; line: WatchLine };
    run.line(v.run, v.line);
  });
  events.addEventListener("run_ended", (e) => {
    const v = JSON.parse((e as MessageEvent).data) as { run: string };
    void run.ended(v.run);
    if (document.body.dataset.view === "runs") void runs.refresh();
  });
  if (teach) {
    const t = teach;
    teach.mount();
    if (explain && teach) void explain.refresh();
    await teach.plots.firstRender;
    await new Promise((r) => requestAnimationFrame(r));
    window.__studioPerf = { firstRender_ms: performance.now(), drag: dragPerf, views: viewPerf, live: livePerf, scrub: scrubPerf };
    document.body.dataset.ready = "1";
    events.addEventListener("states_changed", () => void t.externalChange());
    events.addEventListener("demo_opened", (e) => {
      const p = (JSON.parse((e as MessageEvent).data) as { path: string }).path;
      if (p !== summary.path) {
        const bar = document.createElement("div");
        bar.className = "banner";
        bar.id = "banner-reopened";
        bar.textContent = `Another page opened ${p}. `;
        const b = document.createElement("button");
        b.textContent = "Show it";
        b.addEventListener("click", reload);
        bar.append(b);
        document.querySelector("header")?.after(bar);
      }
    });
  } else {
    window.__studioPerf = { live: livePerf, scrub: scrubPerf };
    document.body.dataset.ready = "1";
  }
}

start().catch((e) => {
  const p = document.createElement("pre");
  p.className = "error";
  p.textContent = `The studio could not start: ${String(e)}`;
  document.body.append(p);
});
