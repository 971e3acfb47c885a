// State lanes: one lane per hand, each state a bar on the page's time axis.
// Drag a bar's edge to move a boundary (snapping to video frames; a neighbour
// sharing the boundary follows), click to select, double-click to rename. Bars
// with a problem are marked and carry the command line's message.

import { Clock } from "./clock";
import { Editor } from "./editor";
import { moveEdge, neighbour } from "./ops";
import { HANDS, Hand } from "./types";

/** What the page measures of a drag: event-to-painted delays, ms. */
export const dragPerf: { frames: number[]; handler: number[] } = { frames: [], handler: [] };

export class Lanes {
  readonly el: HTMLElement;
  private tracks = new Map<Hand, HTMLElement>();
  private area = { left: 0, width: 600 };
  private dragging = false;
  private markLine = new Map<Hand, HTMLElement>();
  private playheads = new Map<Hand, HTMLElement>();
  /** A pending mark: the start a person marked, per hand. */
  marks = new Map<Hand, number>();
  onRename: (i: number) => void = () => {};

  constructor(
    private clock: Clock,
    private editor: Editor,
  ) {
    this.el = document.createElement("div");
    this.el.className = "lanes";
    for (const hand of HANDS) {
      const lane = document.createElement("div");
      lane.className = "lane";
      lane.dataset.hand = hand;
      const label = document.createElement("div");
      label.className = "lane-label";
      label.textContent = hand;
      const track = document.createElement("div");
      track.className = "lane-track";
      track.dataset.hand = hand;
      const ph = document.createElement("div");
      ph.className = "playhead";
      const mark = document.createElement("div");
      mark.className = "mark";
      lane.append(label, track);
      this.el.appendChild(lane);
      this.tracks.set(hand, track);
      this.playheads.set(hand, ph);
      this.markLine.set(hand, mark);
      track.addEventListener("pointerdown", (e) => this.onTrackDown(e, hand));
      // On the track, not on each bar: the first click of a double-click selects,
      // which draws the bars anew, so the second click may land on another element
      // than the first (or its press and release on two), and the browser then sends
      // the double-click to the track. The bar under the pointer is the one meant.
      track.addEventListener("dblclick", (e) => {
        const under = document.elementFromPoint(e.clientX, e.clientY)?.closest<HTMLElement>(".state");
        if (under?.dataset.index !== undefined && track.contains(under)) this.onRename(Number(under.dataset.index));
      });
    }
    clock.onView(() => this.render());
    clock.onTime(() => this.moveTime());
    editor.onChange((c) => {
      if (c === "edit" || c === "selection" || c === "saved") this.render();
    });
  }

  /** Aligns the tracks with the plots' plotting area. */
  align(area: { left: number; width: number }): void {
    this.area = area;
    for (const lane of this.el.querySelectorAll<HTMLElement>(".lane")) {
      const label = lane.querySelector<HTMLElement>(".lane-label");
      if (label) label.style.width = `${area.left}px`;
    }
    for (const t of this.tracks.values()) t.style.width = `${area.width}px`;
    this.render();
  }

  private x(t_ms: number): number {
    const [v0, v1] = this.clock.view;
    return ((t_ms - v0) / (v1 - v0)) * this.area.width;
  }

  private t(clientX: number, track: HTMLElement): number {
    const [v0, v1] = this.clock.view;
    const r = track.getBoundingClientRect();
    return v0 + ((clientX - r.left) / r.width) * (v1 - v0);
  }

  render(): void {
    if (this.dragging) return;
    const problems = new Map<number, string[]>();
    for (const p of this.editor.problems) {
      if (p.index !== null) problems.set(p.index, [...(problems.get(p.index) ?? []), p.message]);
    }
    const sel = this.editor.selectedIndex;
    const [v0, v1] = this.clock.view;
    for (const hand of HANDS) {
      const track = this.tracks.get(hand);
      if (!track) continue;
      track.classList.toggle("active", this.editor.hand === hand);
      const bars: HTMLElement[] = [];
      this.editor.states.states.forEach((st, i) => {
        if (st.hand !== hand || st.end_ms < v0 || st.start_ms > v1) return;
        const bar = document.createElement("div");
        bar.className = "state";
        bar.dataset.index = String(i);
        bar.dataset.hand = hand;
        bar.dataset.name = st.name;
        bar.dataset.startMs = String(st.start_ms);
        bar.dataset.endMs = String(st.end_ms);
        if (st.name === "Idle" || st.name === "Keep State") bar.classList.add("reserved");
        if (i === sel) bar.classList.add("selected");
        const msgs = problems.get(i);
        if (msgs) {
          bar.classList.add("invalid");
          bar.title = msgs.join("\n");
        } else {
          bar.title = `${st.name}: ${(st.start_ms / 1000).toFixed(3)}–${(st.end_ms / 1000).toFixed(3)} s`;
        }
        const name = document.createElement("span");
        name.className = "state-name";
        name.textContent = st.name;
        const hs = document.createElement("div");
        hs.className = "handle start";
        const he = document.createElement("div");
        he.className = "handle end";
        bar.append(hs, name, he);
        this.place(bar, st.start_ms, st.end_ms);
        hs.addEventListener("pointerdown", (e) => this.onHandleDown(e, i, "start", bar));
        he.addEventListener("pointerdown", (e) => this.onHandleDown(e, i, "end", bar));
        bar.addEventListener("pointerdown", (e) => {
          e.stopPropagation();
          this.editor.selectIndex(i);
        });
        bars.push(bar);
      });
      const ph = this.playheads.get(hand);
      const mark = this.markLine.get(hand);
      track.replaceChildren(...bars, ...(ph ? [ph] : []), ...(mark ? [mark] : []));
    }
    this.moveTime();
  }

  private place(bar: HTMLElement, a: number, b: number): void {
    const x0 = this.x(a);
    const x1 = this.x(b);
    bar.style.left = `${x0}px`;
    bar.style.width = `${Math.max(1, x1 - x0)}px`;
  }

  private moveTime(): void {
    for (const hand of HANDS) {
      const ph = this.playheads.get(hand);
      if (ph) ph.style.transform = `translateX(${this.x(this.clock.time_ms)}px)`;
      const mark = this.markLine.get(hand);
      const m = this.marks.get(hand);
      if (mark) {
        mark.style.display = m === undefined ? "none" : "block";
        if (m !== undefined) mark.style.transform = `translateX(${this.x(m)}px)`;
      }
    }
  }

  private onTrackDown(e: PointerEvent, hand: Hand): void {
    const track = this.tracks.get(hand);
    if (!track) return;
    this.editor.setHand(hand);
    this.editor.select(null);
    this.clock.seek(this.t(e.clientX, track));
  }

  private onHandleDown(e: PointerEvent, i: number, edge: "start" | "end", bar: HTMLElement): void {
    e.stopPropagation();
    e.preventDefault();
    const track = this.tracks.get(this.editor.states.states[i].hand);
    if (!track) return;
    // While dragging the bars are moved, not rebuilt: the pointer stays captured.
    this.dragging = true;
    track.setPointerCapture(e.pointerId);
    bar.classList.add("selected");
    this.editor.selectIndex(i);
    const target = track;
    const linked = neighbour(this.editor.states, i, edge);
    const linkedBar =
      linked === null ? null : track.querySelector<HTMLElement>(`.state[data-index="${linked}"]`);
    this.editor.beginPreview();
    document.body.dataset.dragging = "1";
    const move = (ev: PointerEvent) => {
      const t0 = performance.now();
      const t = this.clock.snap(this.t(ev.clientX, track));
      const states = this.editor.states.states;
      moveEdge(this.editor.states, i, edge, t, linked);
      this.place(bar, states[i].start_ms, states[i].end_ms);
      if (linked !== null && linkedBar) this.place(linkedBar, states[linked].start_ms, states[linked].end_ms);
      this.editor.highlightChanged?.();
      dragPerf.handler.push(performance.now() - t0);
      const stamp = ev.timeStamp;
      requestAnimationFrame(() => dragPerf.frames.push(performance.now() - stamp));
    };
    const up = () => {
      target.removeEventListener("pointermove", move);
      target.removeEventListener("pointerup", up);
      target.removeEventListener("pointercancel", up);
      target.releasePointerCapture(e.pointerId);
      this.dragging = false;
      document.body.dataset.dragging = "0";
      const st = this.editor.states.states[i];
      this.editor.commitPreview();
      // The edited state stays selected however the states re-sorted.
      this.editor.select({ hand: st.hand, start_ms: st.start_ms });
    };
    target.addEventListener("pointermove", move);
    target.addEventListener("pointerup", up);
    target.addEventListener("pointercancel", up);
  }
}
