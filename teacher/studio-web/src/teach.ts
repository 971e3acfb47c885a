// The teaching view: the video, the state lanes and the plots on one clock, the
// tools that edit the states (buttons and keys), the two questions, the problems
// with the command line's messages, and the decision so far.

import { ApiError, get, post } from "./api";
import { Clock } from "./clock";
import { Editor } from "./editor";
import { ExplainView } from "./explain";
import { Lanes } from "./lanes";
import * as ops from "./ops";
import { Plots } from "./plots";
import { Questions } from "./questions";
import { StatesFile, Summary } from "./types";
import { VideoPane } from "./video";

function button(id: string, text: string, title: string, onClick: () => void): HTMLButtonElement {
  const b = document.createElement("button");
  b.id = id;
  b.textContent = text;
  b.title = title;
  b.addEventListener("click", () => {
    // Keys stay the page's: Space must play, not press the last button again.
    b.blur();
    onClick();
  });
  return b;
}

function group(...items: HTMLElement[]): HTMLElement {
  const g = document.createElement("span");
  g.className = "tool-group";
  g.append(...items);
  return g;
}

export const KEYS_HELP =
  "← → one frame (Shift: ten) · Space play · [ ] mark a state's start and end · a add · s split at the cursor · " +
  "m merge with the next · r rename · Delete · h other hand · Ctrl+Z / Ctrl+Shift+Z undo / redo · + − 0 zoom";

export class TeachView {
  readonly el: HTMLElement;
  readonly video: VideoPane;
  readonly plots: Plots;
  readonly lanes: Lanes;
  private toast: HTMLElement;
  private problemsEl: HTMLElement;
  private banners: HTMLElement;
  private renameForm: HTMLFormElement;
  private renameInput: HTMLInputElement;
  private renaming = -1;
  private buttons = new Map<string, HTMLButtonElement>();

  constructor(
    summary: Summary,
    private clock: Clock,
    private editor: Editor,
    private explain: ExplainView,
  ) {
    this.el = document.createElement("section");
    this.el.className = "teach";
    this.el.id = "teach";
    this.video = new VideoPane(clock, summary.video ?? null);
    this.plots = new Plots(clock);
    this.lanes = new Lanes(clock, editor);
    this.lanes.onRename = (i) => this.startRename(i);
    this.plots.highlight = () => {
      const st = editor.states.states[editor.selectedIndex];
      return st ? { hand: st.hand, span: [st.start_ms, st.end_ms] } : null;
    };
    editor.highlightChanged = () => this.plots.redraw();
    const questions = new Questions(editor);
    this.toast = document.createElement("div");
    this.toast.className = "toast";
    this.toast.id = "toast";
    this.problemsEl = document.createElement("ul");
    this.problemsEl.className = "problems";
    this.problemsEl.id = "problems";
    this.banners = document.createElement("div");
    this.banners.className = "banners";
    const side = document.createElement("div");
    side.className = "side";
    const help = document.createElement("p");
    help.className = "help";
    help.textContent = KEYS_HELP;
    side.append(questions.el, explain.verdict, this.problemsEl, help);
    const top = document.createElement("div");
    top.className = "top";
    top.append(this.video.el, side);
    this.renameInput = document.createElement("input");
    this.renameInput.id = "rename-input";
    this.renameForm = document.createElement("form");
    this.renameForm.className = "rename";
    this.renameForm.hidden = true;
    this.renameForm.append("name: ", this.renameInput);
    this.renameForm.addEventListener("submit", (e) => {
      e.preventDefault();
      this.finishRename(true);
    });
    this.renameInput.addEventListener("keydown", (e) => {
      if (e.key === "Escape") this.finishRename(false);
    });
    this.el.append(this.banners, top, this.toolbar(), this.renameForm, this.toast, this.lanes.el, this.plots.el);
    editor.onChange((c) => this.onEditor(c));
    document.addEventListener("keydown", (e) => this.onKey(e));
  }

  /** Builds the charts once the view is in the page. */
  mount(): void {
    this.plots.mount();
    this.plots.redraw();
    void this.plots.firstRender.then(() => this.lanes.align(this.plots.plotArea()));
    // The lanes follow the plots' drawn area whenever it is laid out again (a
    // window resized, the tab shown after the page opened on another one).
    this.plots.onLayout = () => this.lanes.align(this.plots.plotArea());
    this.onEditor("edit");
    this.offerBackup();
  }

  private toolbar(): HTMLElement {
    const bar = document.createElement("div");
    bar.className = "toolbar";
    const b = (id: string, text: string, title: string, f: () => void) => {
      const x = button(id, text, title, f);
      this.buttons.set(id, x);
      return x;
    };
    bar.append(
      group(
        b("btn-prev", "◀ frame", "one frame back (←)", () => this.clock.step(-1)),
        b("btn-play", "▶ play", "play / pause (Space)", () => this.video.toggle()),
        b("btn-next", "frame ▶", "one frame on (→)", () => this.clock.step(1)),
      ),
      group(
        b("btn-zoom-in", "+", "zoom in (+)", () => this.clock.zoom(0.5, this.clock.time_ms)),
        b("btn-zoom-out", "−", "zoom out (−)", () => this.clock.zoom(2, this.clock.time_ms)),
        b("btn-fit", "fit", "the whole recording (0)", () => this.clock.fit()),
      ),
      group(
        b("hand-right", "right", "new states and marks go to the right hand", () => this.setHand("right")),
        b("hand-left", "left", "new states and marks go to the left hand (h switches)", () => this.setHand("left")),
      ),
      group(
        b("btn-propose", "Propose states", "the automatic proposal (teacher segment) for both hands", () => void this.propose()),
        b("btn-add", "Add", "add a state at the cursor (a)", () => this.add()),
        b("btn-split", "Split", "split the selected state at the cursor (s)", () => this.apply((d, i) => ops.split(d, i, this.clock.time_ms))),
        b("btn-merge", "Merge →", "merge the selected state with the next one (m)", () => this.apply((d, i) => ops.mergeNext(d, i))),
        b("btn-rename", "Rename", "rename the selected state (r)", () => this.startRename(this.editor.selectedIndex)),
        b("btn-delete", "Delete", "delete the selected state (Delete)", () => this.apply((d, i) => ops.remove(d, i), true)),
      ),
      group(
        b("btn-mark-start", "[ start", "mark a state's start at the cursor ([)", () => this.markStart()),
        b("btn-mark-end", "end ]", "mark its end and add it (])", () => this.markEnd()),
      ),
      group(
        b("btn-undo", "Undo", "undo (Ctrl+Z)", () => this.editor.undo()),
        b("btn-redo", "Redo", "redo (Ctrl+Shift+Z)", () => this.editor.redo()),
      ),
    );
    return bar;
  }

  private say(msg: string): void {
    this.toast.textContent = msg;
    this.toast.dataset.shown = msg ? "1" : "0";
  }

  private setHand(h: "right" | "left"): void {
    this.editor.setHand(h);
  }

  /** Applies an edit to the selected state; reports why it could not. */
  private apply(f: (d: StatesFile, i: number) => string | null, deselect = false): void {
    const i = this.editor.selectedIndex;
    if (i < 0) {
      this.say("select a state first (click it on its lane)");
      return;
    }
    const st = this.editor.states.states[i];
    const err = this.editor.edit(
      (d) => f(d, i),
      (d) => {
        if (deselect) return null;
        const same = d.states.find((x) => x.hand === st.hand && x.start_ms === st.start_ms);
        return same ? { hand: same.hand, start_ms: same.start_ms } : null;
      },
    );
    this.say(err ?? "");
  }

  private add(): void {
    const t = this.clock.time_ms;
    const hand = this.editor.hand;
    const err = this.editor.edit(
      (d) => ops.add(d, hand, t, this.clock.span[1]),
      () => ({ hand, start_ms: t }),
    );
    this.say(err ?? "");
    if (!err) this.startRename(this.editor.selectedIndex);
  }

  private markStart(): void {
    this.lanes.marks.set(this.editor.hand, this.clock.time_ms);
    this.lanes.render();
    this.say(`${this.editor.hand} hand: start marked at ${(this.clock.time_ms / 1000).toFixed(3)} s; press ] at its end`);
  }

  private markEnd(): void {
    const hand = this.editor.hand;
    const start = this.lanes.marks.get(hand);
    if (start === undefined) {
      this.say("mark the start first ([)");
      return;
    }
    const end = this.clock.time_ms;
    const [a, b] = start <= end ? [start, end] : [end, start];
    this.lanes.marks.delete(hand);
    const err = this.editor.edit((d) => ops.paint(d, hand, a, b, "new state"), () => ({ hand, start_ms: a }));
    this.say(err ?? "marked: rename it (r) when the video stops");
    this.lanes.render();
  }

  private startRename(i: number): void {
    const st = this.editor.states.states[i];
    if (!st) {
      this.say("select a state to rename");
      return;
    }
    this.editor.selectIndex(i);
    this.renaming = i;
    this.renameForm.hidden = false;
    this.renameInput.value = st.name;
    this.renameInput.focus();
    this.renameInput.select();
  }

  private finishRename(commit: boolean): void {
    const i = this.renaming;
    this.renaming = -1;
    // Keys go back to the editor at once (a hidden input may keep the focus
    // until the next layout, and would swallow the next key).
    this.renameInput.blur();
    this.renameForm.hidden = true;
    if (commit && i >= 0) {
      const name = this.renameInput.value;
      this.apply((d) => ops.rename(d, i, name));
    }
  }

  private async propose(): Promise<void> {
    const btn = this.buttons.get("btn-propose");
    if (btn) btn.disabled = true;
    try {
      const p = await post<{ states: StatesFile }>("/api/segment");
      const err = this.editor.edit((d) => {
        d.states = p.states.states;
        ops.sortStates(d);
        return null;
      });
      this.say(err ?? `${p.states.states.length} states proposed: correct them on the lanes`);
    } catch (e) {
      this.say(e instanceof ApiError ? e.message : String(e));
    } finally {
      if (btn) btn.disabled = false;
    }
  }

  private offerBackup(): void {
    const b = this.editor.unsavedBackup();
    if (!b) return;
    const d = this.banner("backup", `Edits made in this browser at ${new Date(b.at).toLocaleString()} were never saved.`);
    d.append(
      button("btn-restore", "Restore them", "put them back (undoable)", () => {
        this.editor.edit((x) => {
          x.flipped = b.states.flipped;
          x.slipped = b.states.slipped;
          x.states = b.states.states;
          return null;
        });
        d.remove();
      }),
      button("btn-discard", "Discard", "keep the file as it is", () => {
        this.editor.discardBackup();
        d.remove();
      }),
    );
  }

  private banner(id: string, text: string): HTMLElement {
    this.banners.querySelector(`#banner-${id}`)?.remove();
    const d = document.createElement("div");
    d.className = "banner";
    d.id = `banner-${id}`;
    const p = document.createElement("span");
    p.textContent = text;
    d.append(p);
    this.banners.append(d);
    return d;
  }

  private onEditor(c: string): void {
    const e = this.editor;
    const status = document.getElementById("save-state");
    if (status) {
      status.dataset.state = e.saveState;
      const v = e.version === "absent" ? "no file yet" : `version ${e.version.slice(0, 8)}`;
      status.textContent = {
        saved: `saved · ${v}`,
        saving: "saving…",
        unsaved: "unsaved changes",
        conflict: "changed on disk",
        error: `not saved: ${e.saveError} (retrying)`,
      }[e.saveState];
    }
    const undo = this.buttons.get("btn-undo");
    if (undo) undo.disabled = !e.canUndo;
    const redo = this.buttons.get("btn-redo");
    if (redo) redo.disabled = !e.canRedo;
    for (const h of ["right", "left"] as const) this.buttons.get(`hand-${h}`)?.classList.toggle("on", e.hand === h);
    this.renderProblems();
    if (c === "conflict" && e.conflict) {
      const d = this.banner(
        "conflict",
        `${e.path} was changed on disk by someone else (version ${e.conflict.version.slice(0, 8)}). Nothing was overwritten.`,
      );
      d.append(
        button("btn-take-theirs", "Load the file on disk", "your edits stay one undo away", () => {
          e.takeTheirs();
          d.remove();
        }),
        button("btn-keep-mine", "Keep my edits", "save them over the file on disk", () => {
          e.keepMine();
          d.remove();
        }),
      );
    }
    if (e.fileError) {
      if (!this.banners.querySelector("#banner-file-error")) {
        const d = this.banner("file-error", `The states file cannot be read (the command line says): ${e.fileError}`);
        d.append(button("btn-replace", "Replace it with the page's states", "write the states shown here over it", () => e.replaceUnreadable()));
      }
    } else {
      this.banners.querySelector("#banner-file-error")?.remove();
    }
    if (c === "saved" && e.saveState === "saved" && e.states.states.length) void this.explain.refresh();
    if (c === "edit") this.plots.redraw();
    if (c === "selection") this.plots.redraw();
  }

  private renderProblems(): void {
    const items = this.editor.problems.map((p) => {
      const li = document.createElement("li");
      li.textContent = p.message;
      if (p.index !== null) {
        const i = p.index;
        li.addEventListener("click", () => {
          const st = this.editor.states.states[i];
          if (!st) return;
          this.editor.selectIndex(i);
          this.clock.seek(st.start_ms);
        });
      }
      return li;
    });
    if (!this.editor.states.states.length) {
      const li = document.createElement("li");
      li.className = "hint";
      li.textContent = "No states yet: press “Propose states” and correct them, or mark them with [ and ] while the video plays.";
      items.push(li);
    }
    this.problemsEl.replaceChildren(...items);
  }

  private onKey(e: KeyboardEvent): void {
    const target = e.target as HTMLElement | null;
    if (target && (target.tagName === "INPUT" || target.tagName === "TEXTAREA")) return;
    if (!this.el.isConnected || this.el.hidden) return;
    const ctrl = e.ctrlKey || e.metaKey;
    const k = e.key;
    let handled = true;
    if (ctrl && (k === "z" || k === "Z")) {
      if (e.shiftKey) this.editor.redo();
      else this.editor.undo();
    } else if (ctrl && k === "y") this.editor.redo();
    else if (ctrl) handled = false;
    else if (k === "ArrowRight") this.clock.step(e.shiftKey ? 10 : 1);
    else if (k === "ArrowLeft") this.clock.step(e.shiftKey ? -10 : -1);
    else if (k === " ") this.video.toggle();
    else if (k === "[") this.markStart();
    else if (k === "]") this.markEnd();
    else if (k === "a") this.add();
    else if (k === "s") this.apply((d, i) => ops.split(d, i, this.clock.time_ms));
    else if (k === "m") this.apply((d, i) => ops.mergeNext(d, i));
    else if (k === "r" || k === "F2" || k === "Enter") this.startRename(this.editor.selectedIndex);
    else if (k === "Delete" || k === "Backspace") this.apply((d, i) => ops.remove(d, i), true);
    else if (k === "h") this.setHand(this.editor.hand === "right" ? "left" : "right");
    else if (k === "+" || k === "=") this.clock.zoom(0.5, this.clock.time_ms);
    else if (k === "-") this.clock.zoom(2, this.clock.time_ms);
    else if (k === "0") this.clock.fit();
    else handled = false;
    if (handled) e.preventDefault();
  }

  /** Re-reads the file after someone else changed it, and offers it. */
  async externalChange(): Promise<void> {
    const v = await get<import("./types").StatesView>("/api/states");
    this.editor.offer(v);
  }
}
