// The glove's plots per hand on the page's clock (the paper's Figs. 15–17): force
// (f1…f7, the total and the smoothed total the rules use), the grasp orientation
// angle (closing axis to the vertical axis; below 45° is a vertical grasp) and the
// world-frame acceleration. One x window for all; each view is fetched from
// /api/series downsampled to two points per pixel column. Drag pans, the wheel
// zooms, a click seeks.

import uPlot from "uplot";
import { get } from "./api";
import { Clock } from "./clock";
import { HANDS, Hand, SeriesWindow } from "./types";

interface Kind {
  id: "force" | "grasp" | "accel";
  title: string;
  unit: string;
  height: number;
  series: { ch: string; label: string; stroke: string; width?: number; dash?: number[] }[];
  range?: [number, number];
}

const FINGERS = ["#7a8599", "#8c7aa0", "#a07a8a", "#a08d7a", "#8aa07a", "#7aa098", "#7a93a0"];

const KINDS: Kind[] = [
  {
    id: "force",
    title: "force",
    unit: "N",
    height: 150,
    series: [
      ...FINGERS.map((c, k) => ({ ch: `f${k + 1}`, label: `f${k + 1}`, stroke: c, width: 1 })),
      { ch: "total_n", label: "total", stroke: "#f0f0f0", width: 2 },
      { ch: "smoothed_n", label: "smoothed", stroke: "#f5c542", width: 1.5, dash: [5, 4] },
    ],
  },
  {
    id: "grasp",
    title: "grasp ∠ vertical",
    unit: "°",
    height: 120,
    series: [{ ch: "grasp_deg", label: "closing axis ∠ z", stroke: "#5ad1c8", width: 1.5 }],
    range: [0, 90],
  },
  {
    id: "accel",
    title: "world accel.",
    unit: "m/s²",
    height: 120,
    series: [
      { ch: "gx", label: "x", stroke: "#e0605a", width: 1 },
      { ch: "gy", label: "y", stroke: "#6ad06a", width: 1 },
      { ch: "gz", label: "z", stroke: "#6a9ae0", width: 1 },
    ],
  },
];

const AXIS = { stroke: "#9aa3b2", grid: { stroke: "#2c313c", width: 1 }, ticks: { stroke: "#2c313c" } };
/** Width of every y axis, px: the lanes line up with the plotting areas. */
export const Y_AXIS_PX = 60;

/** What the page measures of its views: from asking for a window to its plots redrawn, ms. */
export const viewPerf: number[] = [];

interface Chart {
  hand: Hand;
  kind: Kind;
  u: uPlot;
  wrap: HTMLElement;
  playhead: HTMLElement;
}

export class Plots {
  readonly el: HTMLElement;
  private charts: Chart[] = [];
  private pending = new Map<Hand, AbortController>();
  private drawnOnce = new Set<Hand>();
  private firstDrawn: (() => void) | null = null;
  /** Called to shade the selected state, [start, end] ms. */
  highlight: () => { hand: Hand; span: [number, number] } | null = () => null;
  readonly firstRender: Promise<void>;
  /** Called after the plots were laid out again and resized to it. */
  onLayout: () => void = () => {};

  constructor(private clock: Clock) {
    this.el = document.createElement("div");
    this.el.className = "plots";
    this.firstRender = new Promise((r) => (this.firstDrawn = r));
  }

  /** Builds the charts (the element must be in the page, to know its width). */
  mount(): void {
    for (const hand of HANDS) {
      const group = document.createElement("div");
      group.className = "hand-plots";
      group.dataset.hand = hand;
      const h = document.createElement("h3");
      h.textContent = `${hand} hand`;
      group.appendChild(h);
      this.el.appendChild(group);
      for (const kind of KINDS) this.charts.push(this.chart(group, hand, kind));
    }
    this.clock.onView(() => this.onView());
    this.clock.onTime(() => this.movePlayheads());
    // The plots are fetched at the width they are drawn: on the first layout, each
    // time it changes (a window resized, the tab shown), never at a guessed width.
    let laidOut = 0;
    new ResizeObserver(() => {
      const w = this.el.clientWidth;
      if (w > 0 && w !== laidOut) {
        laidOut = w;
        this.resize();
        this.onLayout();
      }
    }).observe(this.el);
    this.onView();
  }

  private chart(group: HTMLElement, hand: Hand, kind: Kind): Chart {
    const wrap = document.createElement("div");
    wrap.className = "plot";
    wrap.dataset.hand = hand;
    wrap.dataset.kind = kind.id;
    group.appendChild(wrap);
    const width = Math.max(300, wrap.clientWidth || group.clientWidth || 800);
    const opts: uPlot.Options = {
      width,
      height: kind.height,
      // The legend's values are those at the page's clock (the video, the replay
      // slider), and under the pointer while it is over the plot.
      legend: { show: true, live: true },
      cursor: { drag: { x: false, y: false }, points: { show: false }, y: false },
      scales: {
        x: { time: false, auto: false },
        y: kind.range ? { auto: false, range: kind.range } : { auto: true },
      },
      axes: [
        { ...AXIS, values: (_u, splits) => splits.map((v) => `${(v / 1000).toFixed(v % 1000 === 0 ? 0 : 1)} s`) },
        {
          ...AXIS,
          size: Y_AXIS_PX,
          label: `${kind.title} (${kind.unit})`,
          labelSize: 14,
          labelFont: "11px sans-serif",
          ...(kind.id === "grasp" ? { splits: () => [0, 45, 90] } : {}),
        },
      ],
      series: [
        {},
        ...kind.series.map((s) => ({ label: s.label, stroke: s.stroke, width: s.width ?? 1, dash: s.dash, points: { show: false } })),
      ],
      hooks: {
        draw: [(u: uPlot) => this.decorate(u, hand, kind)],
        // The pointer left the plot: back to the clock's values (after uPlot has
        // finished its own cursor update).
        setCursor: [(u: uPlot) => {
          if (u.cursor.idx == null) queueMicrotask(() => this.legendAtClock(u));
        }],
      },
    };
    const empty: uPlot.AlignedData = [[], ...kind.series.map(() => [])];
    const u = new uPlot(opts, empty, wrap);
    const playhead = document.createElement("div");
    playhead.className = "playhead";
    u.over.appendChild(playhead);
    const c = { hand, kind, u, wrap, playhead };
    this.interact(c);
    return c;
  }

  /** The 45° line on the grasp plot; the selected state shaded. */
  private decorate(u: uPlot, hand: Hand, kind: Kind): void {
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    const hl = this.highlight();
    if (hl && hl.hand === hand) {
      const a = Math.max(left, u.valToPos(hl.span[0], "x", true));
      const b = Math.min(left + width, u.valToPos(hl.span[1], "x", true));
      if (b > a) {
        ctx.fillStyle = "rgba(245, 197, 66, 0.10)";
        ctx.fillRect(a, top, b - a, height);
      }
    }
    if (kind.id === "grasp") {
      const y = u.valToPos(45, "y", true);
      ctx.strokeStyle = "rgba(245, 197, 66, 0.6)";
      ctx.setLineDash([4, 4]);
      ctx.beginPath();
      ctx.moveTo(left, y);
      ctx.lineTo(left + width, y);
      ctx.stroke();
    }
    ctx.restore();
  }

  private interact(c: Chart): void {
    const over = c.u.over;
    let down: { x: number; view: [number, number]; moved: boolean } | null = null;
    over.addEventListener("pointerdown", (e) => {
      over.setPointerCapture(e.pointerId);
      down = { x: e.clientX, view: [...this.clock.view] as [number, number], moved: false };
    });
    over.addEventListener("pointermove", (e) => {
      if (!down) return;
      const dx = e.clientX - down.x;
      if (Math.abs(dx) > 3) down.moved = true;
      if (down.moved) {
        const ms_per_px = (down.view[1] - down.view[0]) / over.clientWidth;
        this.clock.setView(down.view[0] - dx * ms_per_px, down.view[1] - dx * ms_per_px);
      }
    });
    over.addEventListener("pointerup", (e) => {
      if (down && !down.moved) {
        const x = e.clientX - over.getBoundingClientRect().left;
        this.clock.seek(c.u.posToVal(x, "x"));
      }
      down = null;
    });
    over.addEventListener(
      "wheel",
      (e) => {
        e.preventDefault();
        const x = e.clientX - over.getBoundingClientRect().left;
        this.clock.zoom(Math.exp(e.deltaY * 0.0015), c.u.posToVal(x, "x"));
      },
      { passive: false },
    );
  }

  /** The plotting area's left edge and width, relative to the plots' element. */
  plotArea(): { left: number; width: number } {
    const c = this.charts[0];
    if (!c) return { left: Y_AXIS_PX, width: 600 };
    const r = c.u.over.getBoundingClientRect();
    const base = this.el.getBoundingClientRect();
    return { left: r.left - base.left, width: r.width };
  }

  private resize(): void {
    for (const c of this.charts) {
      c.u.setSize({ width: Math.max(300, c.wrap.clientWidth), height: c.kind.height });
    }
    this.onView();
  }

  redraw(): void {
    for (const c of this.charts) c.u.redraw(false, false);
  }

  private movePlayheads(): void {
    const t = this.clock.time_ms;
    for (const c of this.charts) {
      const x = c.u.valToPos(t, "x");
      const inside = x >= 0 && x <= c.u.over.clientWidth;
      c.playhead.style.display = inside ? "block" : "none";
      c.playhead.style.transform = `translateX(${x}px)`;
      if (c.u.cursor.idx == null) this.legendAtClock(c.u);
    }
  }

  /** Shows in `u`'s legend the values at the page's clock. */
  private legendAtClock(u: uPlot): void {
    if (u.status !== 1 || u.cursor.idx != null) return;
    const ts = u.data?.[0] as number[] | undefined;
    if (!ts || ts.length === 0) return;
    const t = this.clock.time_ms;
    let lo = 0;
    let hi = ts.length - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] < t) lo = mid + 1;
      else hi = mid;
    }
    const idx = lo > 0 && Math.abs(ts[lo - 1] - t) < Math.abs(ts[lo] - t) ? lo - 1 : lo;
    u.setLegend({ idx }, false);
  }

  private onView(): void {
    const [t0, t1] = this.clock.view;
    for (const c of this.charts) {
      c.u.setScale("x", { min: t0, max: t1 });
      c.wrap.dataset.t0Ms = String(t0);
      c.wrap.dataset.t1Ms = String(t1);
    }
    this.movePlayheads();
    for (const hand of HANDS) void this.fetch(hand, t0, t1);
  }

  private async fetch(hand: Hand, t0: number, t1: number): Promise<void> {
    this.pending.get(hand)?.abort();
    const ac = new AbortController();
    this.pending.set(hand, ac);
    // Two points per pixel column of the plotting area as drawn (uPlot's box is in
    // device pixels); nothing is asked before the first layout.
    const chart = this.charts.find((c) => c.hand === hand);
    const width = chart ? chart.u.bbox.width / (window.devicePixelRatio || 1) : 0;
    if (!chart || chart.wrap.clientWidth === 0 || width <= 0) {
      // A page opened on another tab has nothing to draw yet: the plots are
      // fetched when their tab is shown (the resize observer sees them laid out).
      if (this.el.offsetParent === null) this.firstDrawn?.();
      return;
    }
    const points = Math.min(20000, Math.max(2, Math.ceil(width) * 2));
    const asked = performance.now();
    let w: SeriesWindow;
    try {
      w = await get<SeriesWindow>(`/api/series?hand=${hand}&t0_ms=${t0}&t1_ms=${t1}&points=${points}`, ac.signal);
    } catch (e) {
      if (e instanceof DOMException && e.name === "AbortError") return;
      for (const c of this.charts.filter((c) => c.hand === hand)) c.wrap.dataset.error = String(e);
      return;
    }
    if (this.pending.get(hand) !== ac) return;
    this.pending.delete(hand);
    const col = (name: string) => w.values[w.channels.indexOf(name)] ?? [];
    for (const c of this.charts.filter((c) => c.hand === hand)) {
      const data: uPlot.AlignedData = [w.t_ms, ...c.kind.series.map((s) => col(s.ch))];
      c.u.batch(() => {
        c.u.setData(data, false);
        c.u.setScale("x", { min: this.clock.view[0], max: this.clock.view[1] });
        if (!c.kind.range) c.u.setScale("y", yRange(data));
      });
      this.legendAtClock(c.u);
      c.wrap.dataset.points = String(w.t_ms.length);
      c.wrap.dataset.asked = String(points);
      c.wrap.dataset.drawn = "1";
    }
    this.movePlayheads();
    viewPerf.push(performance.now() - asked);
    if (!this.drawnOnce.has(hand)) {
      this.drawnOnce.add(hand);
      if (this.drawnOnce.size === HANDS.length) this.firstDrawn?.();
    }
  }
}

function yRange(data: uPlot.AlignedData): { min: number; max: number } {
  let lo = Infinity;
  let hi = -Infinity;
  for (let s = 1; s < data.length; s++) {
    for (const v of data[s] as number[]) {
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  }
  if (!Number.isFinite(lo)) return { min: 0, max: 1 };
  const pad = Math.max((hi - lo) * 0.08, 0.05);
  return { min: lo >= 0 && lo - pad < 0 ? 0 : lo - pad, max: hi + pad };
}
