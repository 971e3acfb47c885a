//! The master's core in a simulated world: the shell around it (effects carried
//! out in order, a journal that keeps what was made durable and may keep part of
//! what was not, crashes and restarts from that journal), a fleet of well-behaved
//! agents on a mock clock, and the faults the tests inject — agents dying and
//! coming back as new incarnations, links cut, reports dropped, master restarts.
//! Every invariant is checked where it could first be broken (a panic names it).

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::{Duration, Instant};

use manyhands_shared::journal::{Entry, Event};
use manyhands_shared::program::{
    FleetProgram, ProgramHash, Sync, build_net, program_hash, timed_program,
};
use manyhands_shared::protocol::Decision;
use manyhands_shared::runtime::Deadlines;

use super::agent::{Proc, STATE_MS};
use crate::core::{Core, Effect, Settings};
use crate::recovery::Policy;

/// The mock clock's step, ms: agents work, heartbeats go and the master ticks at it.
pub const DT_MS: u64 = 20;
/// Heartbeats and the master's beat, ms.
pub const BEAT_MS: u64 = 100;
/// How long a decision lost on its way to a reachable robot may stay missing: the
/// agent knows it lacks it at the next decision or beat (one beat), its next
/// heartbeat says so (two), and the master sends it again at once — or at the
/// heartbeat after (three), if it sent this robot decisions again within the last
/// beat period; a new master's decisions wait for its beat as well (four).
pub const LOST_NOTICED_MS: u64 = 4 * BEAT_MS + 2 * DT_MS;
/// The fleet's id.
const FLEET: &str = "f";
/// The spare's id (a robot of the catalog, no slot of the program).
pub const SPARE: &str = "lift-1";

/// Three lift robots `t-0…t-2` of five states each: states 1 of `t-0` and `t-1`
/// start together (a joint lift), states 3 of all three; `t-2` works alone
/// otherwise.
pub fn program() -> FleetProgram {
    let mut p = timed_program("t", 3, 5, STATE_MS as u32, false);
    p.syncs = vec![
        Sync::Together {
            states: vec![(0, 1), (1, 1)],
        },
        Sync::Together {
            states: vec![(0, 3), (1, 3), (2, 3)],
        },
    ];
    p.net = build_net(&p.machines, &p.syncs).expect("the test program is well formed");
    p
}

/// The policy of a test: `rejoin_ms` of waiting for a lost robot, then a spare
/// (if `reassign`) found within 1.5 s; a catch-up given 10 s.
pub fn policy(rejoin_ms: u64, reassign: bool) -> Policy {
    Policy {
        rejoin_wait: Duration::from_millis(rejoin_ms),
        reassign,
        spare_wait: Duration::from_millis(1_500),
        catch_up_timeout: Duration::from_secs(10),
    }
}

/// When an armed crash comes.
#[derive(Debug, Clone, Copy)]
pub enum Crash {
    /// After this many more effects carried out.
    Count(u32),
    /// Right after carrying out the first effect this is true of.
    After(fn(&Effect) -> bool),
}

/// One robot of the world and its agent process, if one runs.
#[derive(Debug)]
pub struct Robot {
    pub(super) id: String,
    pub(super) slot: Option<u16>,
    pub(super) proc: Option<Proc>,
    pub(super) procs: u32,
    /// Since when the master has not heard from it (dead, cut off, or a new agent
    /// not yet heard).
    pub(super) unreachable_since: Option<u64>,
    pub(super) cut_until: Option<u64>,
    pub(super) drop_next: bool,
    /// The next decision published does not reach it (its session survives).
    pub(super) lose_next: bool,
    /// A decision lost on its way to it and not taken since, and since when it
    /// has been reachable: the master must send it again within
    /// [`LOST_NOTICED_MS`], and until then the robot may work through a hold it
    /// never heard.
    pub(super) lost: Option<(u64, u64)>,
    /// The longest time the master did not hear from it, ms.
    pub(super) away_max_ms: u64,
    /// A report of it was lost (dropped, or sent while cut off) and none arrived
    /// since: the master cannot know (a heartbeat does not carry the number of
    /// the last report), and if it was a completion the run waits for ever.
    pub(super) unnoticed_drop: bool,
    /// The states this robot has performed (its own, or replayed taking a slot
    /// over), whichever of its agents did them: the robot is where they left it.
    pub(super) performed: BTreeSet<(u16, u16)>,
    pub(super) next_beat_ms: u64,
}

impl Robot {
    fn reachable(&self) -> bool {
        self.proc.is_some() && self.cut_until.is_none()
    }

    /// The longest time the master did not hear from it, up to `now_ms`.
    pub fn away_ms(&self, now_ms: u64) -> u64 {
        let open = self.unreachable_since.map_or(0, |t| now_ms - t);
        self.away_max_ms.max(open)
    }

    /// The master hears from it (an admitted agent: a `Joined` is not heard until
    /// admitted, the master that got it may die first): whatever kept it away is
    /// over.
    fn heard(&mut self, now_ms: u64) {
        if let Some(t) = self.unreachable_since.take() {
            self.away_max_ms = self.away_max_ms.max(now_ms - t);
        }
    }
}

/// The master, its journal and the fleet, at mock time `now_ms`.
#[derive(Debug)]
pub struct World {
    pub(super) program: Arc<FleetProgram>,
    pub(super) hash: ProgramHash,
    pub(super) settings: Settings,
    pub(super) base: Instant,
    pub(super) now_ms: u64,
    pub(super) core: Core,
    /// The journal file: records `..synced` are durable.
    pub(super) disk: Vec<Event>,
    pub(super) synced: usize,
    /// What a `SyncSoon` asked to make durable: it is by the next step of time
    /// (the journal's thread syncs within its batch), and a crash before loses it.
    pub(super) soon: Option<usize>,
    pub(super) robots: Vec<Robot>,
    /// Every decision published, in order.
    pub(super) published: Vec<Decision>,
    /// Each (slot, state) authorized, by the decision that did.
    pub(super) authorized: BTreeMap<(u16, u16), u64>,
    /// Per authorization published, the agent processes that took it: (robot,
    /// session).
    pub(super) heard_by: BTreeMap<u64, Vec<(usize, String)>>,
    /// Authorizations granted again because nobody was left to witness them.
    pub(super) unwitnessed_regrants: u32,
    /// An armed crash, and how many records the journal keeps of what was
    /// appended since the last sync.
    pub(super) crash: Option<(Crash, usize)>,
    pub(super) restarts: u32,
    /// Decisions the master sent again.
    pub(super) resent: u32,
    /// Why the master gave up (its tick failed).
    pub(super) failed: Option<String>,
    pub(super) next_master_beat_ms: u64,
}

impl World {
    /// A first master and every robot's agent started at time 0 (`spare`: the
    /// catalog's `lift-1` stands by too).
    pub fn new(policy: Policy, spare: bool) -> World {
        let program = Arc::new(program());
        let hash = program_hash(&program);
        let settings = Settings {
            fleet: FLEET.into(),
            assemble_timeout: Duration::from_secs(60),
            deadlines: Deadlines::default(),
            policy,
            decision_key: [5; 32],
        };
        let base = Instant::now();
        let core = Core::new(settings.clone(), program.clone(), hash, base);
        let mut ids: Vec<(String, Option<u16>)> = program
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id.clone(), Some(i as u16)))
            .collect();
        if spare {
            ids.push((SPARE.into(), None));
        }
        let robots = ids
            .into_iter()
            .map(|(id, slot)| Robot {
                id,
                slot,
                proc: None,
                procs: 0,
                unreachable_since: Some(0),
                cut_until: None,
                drop_next: false,
                lose_next: false,
                lost: None,
                away_max_ms: 0,
                unnoticed_drop: false,
                performed: BTreeSet::new(),
                next_beat_ms: 0,
            })
            .collect();
        let mut w = World {
            program,
            hash,
            settings,
            base,
            now_ms: 0,
            core,
            disk: Vec::new(),
            synced: 0,
            soon: None,
            robots,
            published: Vec::new(),
            authorized: BTreeMap::new(),
            heard_by: BTreeMap::new(),
            unwitnessed_regrants: 0,
            crash: None,
            restarts: 0,
            resent: 0,
            failed: None,
            next_master_beat_ms: 0,
        };
        for i in 0..w.robots.len() {
            w.back(i);
        }
        w.pump();
        w
    }

    pub fn now(&self) -> Instant {
        self.base + Duration::from_millis(self.now_ms)
    }

    /// Whether the run is over (or the master gave up).
    pub fn over(&self) -> bool {
        self.core.done().is_some() || self.failed.is_some()
    }

    /// Robot `i`'s agent starts again, a new process (if none runs).
    pub fn back(&mut self, i: usize) {
        let now = self.now();
        let r = &mut self.robots[i];
        if r.proc.is_some() {
            return;
        }
        r.procs += 1;
        let session = format!("{}/{}", r.id, r.procs);
        r.proc = Some(Proc::new(&r.id, session.clone(), r.slot, self.hash));
        r.cut_until = None;
        r.drop_next = false;
        r.lose_next = false;
        r.lost = None;
        r.unnoticed_drop = false;
        r.next_beat_ms = self.now_ms;
        let id = r.id.clone();
        self.core.on_token(&id, "lift", &session, true, now);
        self.pump();
    }

    /// Robot `i`'s agent dies: its heartbeats stop, and (`token_goes`) its
    /// liveliness token goes (a frozen process keeps it).
    pub fn silence(&mut self, i: usize, token_goes: bool) {
        let now = self.now();
        let r = &mut self.robots[i];
        let Some(p) = r.proc.take() else { return };
        r.unreachable_since.get_or_insert(self.now_ms);
        r.cut_until = None;
        if token_goes {
            let id = r.id.clone();
            self.core.on_token(&id, "lift", &p.session, false, now);
            self.pump();
        }
    }

    /// Robot `i`'s link to the master is cut for `ms`: nothing it sends arrives (its
    /// token stays: the cut is shorter than a session's lease). What the master
    /// says still reaches it (a decision lost on its way is [`World::lose_next`]).
    pub fn cut(&mut self, i: usize, ms: u64) {
        let r = &mut self.robots[i];
        if r.reachable() {
            r.cut_until = Some(self.now_ms + ms);
            r.unreachable_since.get_or_insert(self.now_ms);
        }
    }

    /// The next decision the master publishes is lost on its way to robot `i`,
    /// whose session survives: its heartbeats show it lacking, and the master
    /// sends it again. Only once the agent is admitted: its lost admission is
    /// answered by its `Joined` retry (an agent not admitted is heard only
    /// through those), which this model leaves out — a retry lost too leaves a
    /// gap in the agent's report numbers that no resync closes.
    pub fn lose_next(&mut self, i: usize) {
        self.robots[i].lose_next = true;
    }

    /// The next report robot `i` sends is lost.
    pub fn drop_next(&mut self, i: usize) {
        self.robots[i].drop_next = true;
    }

    /// The master crashes after carrying out `after` more effects (at once if
    /// `None`); `keep` of the records it appended since its last sync survive.
    pub fn restart(&mut self, after: Option<u32>, keep: usize) {
        match after {
            None => {
                self.crash = None;
                self.crash_now(keep);
                self.pump();
            }
            Some(n) => self.crash = Some((Crash::Count(n), keep)),
        }
    }

    /// The master crashes when `at` comes (see [`World::restart`] for `keep`).
    pub fn crash_at(&mut self, at: Crash, keep: usize) {
        self.crash = Some((at, keep));
    }

    /// The first `n` records of the journal, as the server reads them back.
    pub(super) fn entries(&self, n: usize) -> Vec<Entry> {
        self.disk[..n]
            .iter()
            .enumerate()
            .map(|(i, e)| Entry {
                seq: i as u64 + 1,
                wall_ns: 0,
                event: e.clone(),
            })
            .collect()
    }

    fn crash_now(&mut self, keep: usize) {
        let now = self.now();
        let kept = self.synced + keep.min(self.disk.len() - self.synced);
        self.disk.truncate(kept);
        self.synced = kept;
        self.soon = None;
        self.check_disk();
        // Reports on their way to the dead master are lost, and the new master
        // has heard from nobody yet.
        for r in &mut self.robots {
            // A decision of the dead master lost on its way is not the next
            // master's to send again: it resynchronises the robots from its
            // journal (the run's end is still checked).
            r.lost = None;
            if let Some(p) = r.proc.as_mut() {
                p.take_reports();
            }
            r.unreachable_since.get_or_insert(self.now_ms);
        }
        let entries = self.entries(self.disk.len());
        self.core = Core::resume(
            self.settings.clone(),
            self.program.clone(),
            self.hash,
            &entries,
            now,
        )
        .unwrap_or_else(|e| panic!("the master cannot resume from its own journal: {e}"));
        self.restarts += 1;
        // Its liveliness subscription's history: every token up now.
        for r in &self.robots {
            if let Some(p) = &r.proc {
                self.core.on_token(&r.id, "lift", &p.session, true, now);
            }
        }
    }

    /// Carries out the core's effects and delivers what agents say, until quiet.
    pub fn pump(&mut self) {
        loop {
            let effects = self.core.take_effects();
            let mut busy = !effects.is_empty();
            for e in effects {
                match self.crash {
                    Some((Crash::Count(0), keep)) => {
                        self.crash = None;
                        self.crash_now(keep);
                        break;
                    }
                    Some((Crash::Count(n), keep)) => self.crash = Some((Crash::Count(n - 1), keep)),
                    Some((Crash::After(when), keep)) if when(&e) => {
                        self.carry_out(e);
                        self.crash = None;
                        self.crash_now(keep);
                        break;
                    }
                    _ => {}
                }
                self.carry_out(e);
            }
            let now = self.now();
            for i in 0..self.robots.len() {
                let r = &mut self.robots[i];
                let reachable = r.reachable();
                let out = r.proc.as_mut().map(Proc::take_reports).unwrap_or_default();
                for rep in out {
                    busy = true;
                    let r = &mut self.robots[i];
                    if !reachable {
                        // Lost in the cut.
                        r.unnoticed_drop = true;
                        continue;
                    }
                    if r.drop_next {
                        r.drop_next = false;
                        r.unnoticed_drop = true;
                        continue;
                    }
                    r.unnoticed_drop = false;
                    if rep.incarnation != 0 {
                        r.heard(self.now_ms);
                    }
                    let key = format!("mh/{FLEET}/report/{}", rep.robot);
                    self.core.on_report(&key, rep, now);
                }
            }
            if !busy {
                return;
            }
        }
    }

    fn carry_out(&mut self, e: Effect) {
        match e {
            Effect::Journal(ev) => {
                self.check_journalled(&ev);
                self.disk.push(ev);
            }
            Effect::Sync => {
                self.synced = self.disk.len();
                self.soon = None;
            }
            Effect::SyncSoon => self.soon = Some(self.disk.len()),
            Effect::Publish(d) => {
                self.check_published(&d);
                let mut heard = Vec::new();
                for (i, r) in self.robots.iter_mut().enumerate() {
                    let Some(p) = r.proc.as_mut() else { continue };
                    // Only an admitted agent loses a decision here: one lost on
                    // its way to an agent not admitted yet is its admission or
                    // nothing it acts on (see `World::lose_next`).
                    if p.incarnation != 0 && std::mem::take(&mut r.lose_next) {
                        // The latest lost counts (all before it must come too);
                        // the wait counts from the first.
                        let since = r.lost.map_or(self.now_ms, |(_, t)| t);
                        r.lost = Some((d.seq, since));
                        continue;
                    }
                    if let Err(why) = p.on_decision(&d) {
                        panic!("(a) {why}: {d:?}");
                    }
                    if p.incarnation != 0 {
                        heard.push((i, p.session.clone()));
                    }
                }
                if matches!(
                    d.kind,
                    manyhands_shared::protocol::DecisionKind::Authorize(_)
                ) {
                    self.heard_by.insert(d.seq, heard);
                }
                self.published.push(d);
            }
            Effect::Resend(d) => {
                assert!(
                    self.published.contains(&d),
                    "(a) only a decision published is sent again: {d:?}"
                );
                self.resent += 1;
                for (i, r) in self.robots.iter_mut().enumerate() {
                    let Some(p) = r.proc.as_mut() else { continue };
                    if let Err(why) = p.on_decision(&d) {
                        panic!("(a) {why}, sent again: {d:?}");
                    }
                    if let Some(heard) = self.heard_by.get_mut(&d.seq)
                        && p.incarnation != 0
                        && !heard.iter().any(|(_, s)| *s == p.session)
                    {
                        heard.push((i, p.session.clone()));
                    }
                }
            }
            Effect::LogRefusals(_) => {}
        }
    }

    /// Time passes, `ms` (in steps of [`DT_MS`]), until the run is over.
    pub fn advance(&mut self, ms: u64) {
        let end = self.now_ms + ms;
        while self.now_ms < end && !self.over() {
            self.now_ms += DT_MS;
            if let Some(s) = self.soon.take() {
                self.synced = self.synced.max(s);
            }
            let now = self.now();
            for i in 0..self.robots.len() {
                let r = &mut self.robots[i];
                if r.cut_until.is_some_and(|t| t <= self.now_ms) {
                    r.cut_until = None;
                }
                let reachable = r.reachable();
                let Some(p) = r.proc.as_mut() else { continue };
                p.on_time(self.now_ms);
                let moved = p.run(DT_MS);
                let mut late = None;
                if let Some((seq, since)) = r.lost {
                    if p.decision_seq() >= seq {
                        r.lost = None;
                    } else if !reachable || p.incarnation == 0 {
                        // Cut off, or not admitted (its heartbeats say nothing to
                        // the master): the wait counts from when it is heard.
                        r.lost = Some((seq, self.now_ms));
                    } else if self.now_ms - since > LOST_NOTICED_MS {
                        late = Some((seq, self.now_ms - since));
                    }
                }
                let beat = (self.now_ms >= r.next_beat_ms).then(|| p.heartbeat());
                if beat.is_some() {
                    r.next_beat_ms = self.now_ms + BEAT_MS;
                }
                if let Some((seq, ms)) = late {
                    panic!(
                        "(f) {} still lacks decision {seq}, lost on its way {ms} ms ago: the master did not send it again\n{}",
                        self.robots[i].id,
                        self.story()
                    );
                }
                if let Some(m) = moved {
                    self.check_moved(i, m);
                }
                if let Some(h) = beat
                    && reachable
                {
                    if h.incarnation != 0 {
                        self.robots[i].heard(self.now_ms);
                    }
                    let key = format!("mh/{FLEET}/heartbeat/{}", h.robot);
                    self.core.on_heartbeat(&key, h, now);
                }
            }
            self.pump();
            if self.now_ms >= self.next_master_beat_ms {
                self.next_master_beat_ms = self.now_ms + BEAT_MS;
                let b = self.core.beat();
                for p in self.robots.iter_mut().filter_map(|r| r.proc.as_mut()) {
                    p.on_beat(&b);
                }
            }
            if let Err(e) = self.core.tick(now) {
                self.failed = Some(e);
            }
            self.pump();
        }
    }

    /// The faults end: every agent runs and is reachable, no crash is armed, no
    /// report is dropped; time runs until the run is over, `limit_ms` at most.
    pub fn calm(&mut self, limit_ms: u64) {
        self.crash = None;
        for i in 0..self.robots.len() {
            self.robots[i].drop_next = false;
            if self.robots[i].cut_until.is_some() {
                self.robots[i].cut_until = Some(self.now_ms);
            }
            self.back(i);
        }
        self.advance(limit_ms);
    }
}
