// The shapes of the studio API's answers (docs/studio-api.md).

export type Hand = "right" | "left";
export const HANDS: Hand[] = ["right", "left"];

export interface StateSpan {
  hand: Hand;
  name: string;
  start_ms: number;
  end_ms: number;
}

/** The states format: two answers and the states of both hands. */
export interface StatesFile {
  flipped?: boolean | null;
  slipped?: boolean | null;
  states: StateSpan[];
}

export interface Problem {
  index: number | null;
  hand: Hand | null;
  message: string;
}

export interface StatesView {
  path: string;
  version: string;
  exists: boolean;
  source: "file" | "mcap" | "none";
  origin: string;
  error: string | null;
  text: string;
  problems: Problem[];
  unanswered: ("flipped" | "slipped")[];
  states: StatesFile | null;
}

export interface Failed {
  path: string;
  error: string;
}

export interface Summary {
  open: boolean;
  failed: Failed | null;
  path?: string;
  kind?: string;
  files?: { demo: string; frames: string | null; states: string; video: string | null };
  teacher_args?: string[];
  hands?: { hand: Hand; samples: number; first_ms: number | null; last_ms: number | null }[];
  span_ms?: [number, number] | null;
  frames?: { count: number; assumed: boolean; first_ms: number | null; last_ms: number | null };
  video?: { url: string; type: string } | null;
  channels?: string[];
}

export interface SeriesWindow {
  t0_ms: number;
  t1_ms: number;
  samples: number;
  raw: boolean;
  t_ms: number[];
  channels: string[];
  values: number[][];
}

export interface RuleRecord {
  rule: number;
  outcome: "pass" | "fail";
  detail: string;
}

export interface Explanation {
  executable: boolean;
  hands: number;
  style: string;
  bimanual: string;
  support_required: boolean;
  trajectory_possible: boolean;
  per_hand: {
    hand: Hand;
    grasp: string;
    peak_force_n: number;
    peak_at_ms: number;
    force_need_n: number;
    force_shared: boolean;
    window_ms: [number, number];
    motion: string;
  }[];
  robots: { id: string; type: string; role: string }[];
  failed_rule: number | null;
  failure: string | null;
  rules: RuleRecord[];
  table5: Record<string, string>;
}

// ---- Part 2: mapping, compile, runs ----

export interface Param {
  key: string;
  kind: "number" | "bool" | "sensor" | "cmp" | "lift_target" | "events";
  unit: string;
}
export interface BehaviorSpec {
  name: string;
  action: string;
  sign: number;
  params: Param[];
}
export interface EventSpec {
  event: string;
  params: Param[];
}
/** A behavior as the mapping file writes it (`behavior` is the action's tag). */
export type Action = { behavior: string } & Record<string, unknown>;
/** A stop event as the mapping file writes it. */
export type StopEvent = { event: string } & Record<string, unknown>;

export interface MapStep {
  priority?: number;
  actions: Action[];
  until: StopEvent;
  timeout_ms: number | null;
  text?: string;
}
export interface MapState {
  name: string;
  primitive: string | null;
  origin: { hand: Hand; name: string; start_ms: number; end_ms: number } | null;
  from: "template" | "mapping_file" | "support";
  expected_ms: number;
  deadline_ms: number;
  needs_grip: boolean;
  text: string;
  steps: MapStep[];
  template: MapStep[];
}
export interface MapRobot {
  id: string;
  type: string;
  role: string;
  hand: Hand | null;
  forward: [number, number];
  text: string;
  library: { behaviors: string[]; sensors: { sensor: string; unit: string }[] };
  states: MapState[];
}
export interface MapProblem {
  message: string;
  field: string | null;
  override?: number | null;
  robot?: string | null;
  state?: string | null;
  step?: number | null;
  action?: number | null;
  part?: string | null;
  param?: string | null;
}
export interface MappingView {
  path: string;
  exists: boolean;
  version: string;
  text: string;
  robots: MapRobot[];
  behaviors: BehaviorSpec[];
  events: EventSpec[];
  syncs: unknown[];
  problems: MapProblem[];
  show: string | null;
  show_error: string | null;
  command: string[];
}

export interface CompiledView {
  path: string;
  hash: string;
  short: string;
  bytes: number;
  task: { name: string; hands: number; style: string; bimanual: string };
  summary: string | null;
  verified: string | null;
  check_error: string | null;
  machines: { robot: string; type: string; role: string; states: { name: string; expected_ms: number; deadline_ms: number; steps: string[] }[] }[];
  syncs: string[];
  net: { places: number; transitions: number; initial: number };
  svg: string | null;
  svg_error: string | null;
  command: string[];
  stale: boolean;
}

/** A line of `fleet watch` (docs/studio-api.md). */
export type WatchLine = { event: string; t_s?: number; unix_ms?: number } & Record<string, unknown>;

export interface RunSummary {
  id: string;
  dir: string;
  task: string | null;
  started_unix_ms: number | null;
  state: "running" | "ended" | "refused" | "incomplete" | "starting";
  success: boolean | null;
  closed_reason: string | null;
  refused: string | null;
  faults: string[];
  holds: number;
  sim_time_s: number | null;
  wall_time_s: number | null;
  clock: Record<string, unknown> | null;
  by_studio: boolean;
  replay: boolean;
}
export interface StateRun {
  robot: string;
  slot: number;
  state: string;
  start_s: number;
  end_s: number | null;
  authorized_wall_s: number | null;
}
export interface RunResult {
  success: boolean;
  closed_reason: string;
  /** Why the run failed, in words (null on success). */
  why?: string | null;
  program_hash?: string | null;
  task?: { name: string } | null;
  sim_time_s: number | null;
  wall_time_s: number | null;
  robots: { id: string; type: string; role: string }[];
  states: StateRun[];
  authorizations: { seq: number; wall_s: number; robot: string; slot: number; state: string }[];
  holds: Record<string, unknown>[];
  holding: { robot: string; holding: boolean; time_s: number; reason: string }[];
  faults: string[];
  world: Record<string, unknown>;
}
export interface RunDetail extends RunSummary {
  result: RunResult | null;
  note: Record<string, unknown> | null;
  program: { hash: string; task: string; robots: { id: string; type: string; role: string; states: string[] }[] } | null;
  events: WatchLine[];
}
export interface Replay {
  t_s: number[];
  entities: { id: string; frame: string; size: [number, number, number]; offset: [number, number, number]; color: [number, number, number, number] }[];
  frames: { frame: string; x: number[]; y: number[]; z: number[]; qx: number[]; qy: number[]; qz: number[]; qw: number[] }[];
  robots: { id: string; lift_m: number[]; opening_m: number[]; jaw_force_n: number[]; held: number[] }[];
  measures: Record<string, number[]>;
  truncated: string | null;
}
