// The compile view: compile the saved states and mapping file from the page, and
// see the program — its hash, the command line's summary with the net's
// verification (markings explored, deadlock-free) or the error, each robot's state
// machine, the synchronisations, and the program drawn by Graphviz.

import { ApiError, get, post } from "./api";
import { btn, el } from "./dom";
import { CompiledView } from "./types";

export class CompileView {
  readonly el: HTMLElement;
  private out = el("div", "compile-out");
  last: CompiledView | null = null;

  constructor() {
    this.el = el("section", "compile");
    this.el.id = "compile";
    const head = el("div", "view-head");
    const b = btn("", "Compile", "compile the saved states and mapping into the verified, hashed program", () => void this.compile());
    b.id = "btn-compile";
    head.append(el("h2", undefined, "Compile"), b);
    this.el.append(head, this.out);
  }

  /** Shows the program compiled last, if any. */
  async refresh(): Promise<void> {
    if (this.el.dataset.state === "compiling") return;
    try {
      this.render(await get<CompiledView>("/api/compile"));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) {
        this.out.replaceChildren(el("p", "muted", "Not compiled yet."));
        this.el.dataset.state = "none";
      } else this.fail(e);
    }
  }

  async compile(): Promise<CompiledView | null> {
    this.el.dataset.state = "compiling";
    this.out.replaceChildren(el("p", "muted", "compiling…"));
    try {
      const v = await post<CompiledView>("/api/compile");
      this.render(v);
      return v;
    } catch (e) {
      this.fail(e);
      return null;
    }
  }

  private fail(e: unknown): void {
    this.last = null;
    const p = el("p", "error cli-error", `teacher: error: ${e instanceof ApiError ? e.message : String(e)}`);
    p.id = "compile-error";
    this.out.replaceChildren(p);
    this.el.dataset.state = "error";
  }

  private render(v: CompiledView): void {
    this.last = v;
    const parts: HTMLElement[] = [];
    const facts = el("table", "facts");
    const add = (k: string, val: string, id: string) => {
      const tr = el("tr");
      const td = el("td", undefined, val);
      td.id = id;
      tr.append(el("th", undefined, k), td);
      facts.append(tr);
    };
    add("program", v.path, "compile-path");
    add("hash", v.hash, "compile-hash");
    add("net", `${v.net.places} places, ${v.net.transitions} transitions`, "compile-net");
    add("verification", v.verified ?? v.check_error ?? "—", "compile-verified");
    parts.push(facts);
    if (v.stale) parts.push(el("p", "banner", "The states or the mapping changed since: compile again to run them."));
    if (v.summary) {
      const s = el("pre", "cli", v.summary);
      s.id = "compile-summary";
      parts.push(s);
    }
    parts.push(el("code", "command", v.command.join(" ")));
    const machines = el("div", "machines");
    for (const m of v.machines) {
      const box = el("div", "machine");
      box.dataset.robot = m.robot;
      box.append(el("h3", undefined, `${m.robot} (${m.type}, ${m.role})`));
      const ol = el("ol");
      for (const s of m.states) {
        const li = el("li", undefined, `${s.name} — expected ${(s.expected_ms / 1000).toFixed(1)} s, deadline ${(s.deadline_ms / 1000).toFixed(1)} s`);
        li.dataset.state = s.name;
        const steps = el("ul", "steps");
        for (const t of s.steps) steps.append(el("li", "step-text", t));
        li.append(steps);
        ol.append(li);
      }
      box.append(ol);
      machines.append(box);
    }
    parts.push(el("h3", undefined, "State machines"), machines);
    const syncs = el("ul", "syncs");
    syncs.id = "compile-syncs";
    for (const s of v.syncs) syncs.append(el("li", undefined, s));
    parts.push(el("h3", undefined, "Synchronisations"), syncs);
    const fig = el("div", "net-svg");
    fig.id = "compile-svg";
    if (v.svg) {
      fig.innerHTML = v.svg;
      // Fitted to the page's width; a click shows it at full size (scrollable), a
      // second click fits it again.
      fig.title = "click to zoom in or out";
      fig.addEventListener("click", () => fig.classList.toggle("zoomed"));
    } else fig.append(el("p", "error", v.svg_error ?? "no drawing"));
    parts.push(el("h3", undefined, "State machines and coordination net (Graphviz)"), fig);
    this.out.replaceChildren(...parts);
    this.el.dataset.state = "ready";
  }
}
