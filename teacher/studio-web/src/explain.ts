// The classification and explanation of the saved states: exactly the JSON of
// `teacher explain --json`, shown rule by rule. Times in a rule's text are links
// that seek the video and the plots there.

import { ApiError, get } from "./api";
import { Clock, fmtS } from "./clock";
import { Explanation } from "./types";

/** The columns of the paper's Table 5, in its order. */
const TABLE5_ORDER = ["hands_used", "type_of_grasping", "force_required", "motion_trajectory", "support_required", "decision"];

/** "9.43 s" and "8.72–19.00 s" in a rule's text. */
const SECONDS = /(\d+(?:\.\d+)?)(?:–(\d+(?:\.\d+)?))? s\b/g;

function el<K extends keyof HTMLElementTagNameMap>(tag: K, cls?: string, text?: string): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

export class ExplainView {
  readonly el: HTMLElement;
  /** The short verdict shown in the teaching view. */
  readonly verdict: HTMLElement;
  last: Explanation | null = null;
  private seq = 0;

  constructor(private clock: Clock) {
    this.el = el("section", "explain");
    this.el.id = "explain";
    this.verdict = el("div", "verdict");
    this.verdict.id = "verdict";
  }

  private seekLink(t_ms: number, text: string): HTMLElement {
    const a = el("a", "seek", text);
    a.href = "#teach";
    a.dataset.tMs = String(t_ms);
    a.addEventListener("click", () => this.clock.seek(t_ms));
    return a;
  }

  /** A rule's text with its times as links. */
  private linked(text: string): HTMLElement {
    const p = el("span", "detail");
    let last = 0;
    for (const m of text.matchAll(SECONDS)) {
      const at = m.index ?? 0;
      p.append(text.slice(last, at));
      p.append(this.seekLink(parseFloat(m[1]) * 1000, m[2] ? `${m[1]}` : m[0]));
      if (m[2]) {
        p.append("–");
        p.append(this.seekLink(parseFloat(m[2]) * 1000, `${m[2]} s`));
      }
      last = at + m[0].length;
    }
    p.append(text.slice(last));
    return p;
  }

  /** What to do on the page before an explanation can be asked (no states yet,
   * a question open), or null: then the server is asked. */
  pending: () => string | null = () => null;

  async refresh(): Promise<void> {
    const seq = ++this.seq;
    const wait = this.pending();
    if (wait) {
      this.last = null;
      this.el.replaceChildren(el("h2", undefined, "Explanation"), el("p", "muted pending", wait));
      this.el.dataset.state = "pending";
      this.verdict.textContent = wait;
      this.verdict.className = "verdict pending";
      return;
    }
    this.el.dataset.state = "loading";
    let a: Explanation;
    try {
      a = await get<Explanation>("/api/explain");
    } catch (e) {
      if (seq !== this.seq) return;
      this.last = null;
      const msg = e instanceof ApiError ? e.message : String(e);
      this.el.replaceChildren(el("h2", undefined, "Explanation"), el("p", "error cli-error", msg));
      this.el.dataset.state = "error";
      this.verdict.textContent = e instanceof ApiError && e.field ? "Answer the questions to see the decision." : msg;
      this.verdict.className = "verdict pending";
      return;
    }
    if (seq !== this.seq) return;
    this.last = a;
    this.render(a);
  }

  private render(a: Explanation): void {
    const parts: HTMLElement[] = [el("h2", undefined, "Explanation")];
    const head = el("p", a.executable ? "executable" : "not-executable");
    head.textContent = `${a.hands} hand(s), manipulation style ${a.style}, bimanual ${a.bimanual}` +
      (a.support_required ? ", support required" : "");
    parts.push(head);
    if (!a.executable) {
      const box = el("div", "failure");
      box.id = "not-executable";
      box.append(el("strong", undefined, `Not executable — rule ${a.failed_rule}: `), this.linked(a.failure ?? ""));
      parts.push(box);
    }
    const hands = el("table", "per-hand");
    hands.append(rowOf(["hand", "grasp", "peak force", "at", "force need", "window", "motion"], "th"));
    for (const h of a.per_hand) {
      const tr = rowOf([h.hand, h.grasp, `${h.peak_force_n} N`, "", `${h.force_need_n} N${h.force_shared ? " (shared)" : ""}`, "", h.motion]);
      tr.children[3].append(this.seekLink(h.peak_at_ms, fmtS(h.peak_at_ms)));
      tr.children[5].append(this.seekLink(h.window_ms[0], fmtS(h.window_ms[0])), "–", this.seekLink(h.window_ms[1], fmtS(h.window_ms[1])));
      hands.append(tr);
    }
    parts.push(hands);
    const rules = el("ol", "rules");
    for (const r of a.rules) {
      const li = el("li", `rule ${r.outcome}`);
      li.dataset.rule = String(r.rule);
      // A rule that fails without deciding the task (rule 3 failing leads to rule
      // 4) is not met, not a failure: red only for the rule that made the task
      // not executable.
      const fatal = r.outcome !== "pass" && !a.executable && a.failed_rule === r.rule;
      const word = r.outcome === "pass" ? "pass" : fatal ? "FAIL" : "not met";
      li.className = `rule ${r.outcome === "pass" ? "pass" : fatal ? "fail" : "not-met"}`;
      li.append(el("span", "rule-no", `rule ${r.rule}`), el("span", "outcome", word), this.linked(r.detail));
      rules.append(li);
    }
    parts.push(el("h3", undefined, "Rules"), rules);
    const t5 = el("table", "table5");
    t5.id = "table5";
    for (const k of TABLE5_ORDER) if (k in a.table5) t5.append(rowOf([k.replace(/_/g, " "), a.table5[k]]));
    parts.push(el("h3", undefined, "Table 5 row"), t5);
    const robots = el("table", "robots");
    robots.id = "robots";
    robots.append(rowOf(["robot", "type", "role"], "th"));
    for (const r of a.robots) robots.append(rowOf([r.id, r.type, r.role]));
    parts.push(el("h3", undefined, "Robots"), robots);
    const raw = el("details", "raw");
    raw.append(el("summary", undefined, "the answer as JSON, as the command line gives it"));
    const pre = el("pre");
    pre.id = "explain-json";
    pre.textContent = JSON.stringify(a, null, 2);
    raw.append(pre);
    parts.push(raw);
    this.el.replaceChildren(...parts);
    this.el.dataset.state = "ready";
    this.verdict.className = `verdict ${a.executable ? "ok" : "bad"}`;
    this.verdict.textContent = a.executable
      ? `Decision: ${a.table5.decision}`
      : `Not executable — rule ${a.failed_rule}: ${a.failure}`;
  }
}

function rowOf(cells: string[], tag: "td" | "th" = "td"): HTMLTableRowElement {
  const tr = document.createElement("tr");
  for (const c of cells) {
    const td = document.createElement(tag);
    td.textContent = c;
    tr.append(td);
  }
  return tr;
}
