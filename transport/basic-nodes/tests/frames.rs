//! The two frames through real iceoryx2 ports, world side and controller side in one
//! process: one sample and one notification each way; an answer re-sent for the tick
//! carries its commands again, one to the start gate carries none.

use manyhands_basic_nodes::config::{RunCleanup, leftovers, node};
use manyhands_basic_nodes::payload::{
    Answer, BaseCommand, Commands, GATE_TICK, SensorFrame, Stamp, answer_flags,
};
use manyhands_basic_nodes::services::drain;
use manyhands_basic_nodes::{ControllerNodes, RobotNodes};

fn answer(tick: u64, seq: u64, flags: u32) -> Answer {
    Answer {
        stamp: Stamp {
            tick,
            time_ns: tick * 10_000_000,
        },
        decision_seq: seq,
        flags,
        pid: std::process::id(),
    }
}

#[test]
fn a_tick_is_one_frame_and_one_wake_up_each_way() {
    let run = format!("u{}frm", std::process::id());
    {
        let _cleanup = RunCleanup::new(&run);
        let world_node = node(&run, "world").expect("world node");
        let agent_node = node(&run, "agent-lift-1").expect("agent node");
        let world = RobotNodes::open(&world_node, "lift-1").expect("robot side");
        let agent = ControllerNodes::open(&agent_node, "lift-1").expect("controller side");

        // The start gate: answered with flags only.
        let mut f = SensorFrame {
            stamp: Stamp {
                tick: GATE_TICK,
                time_ns: 0,
            },
            ..SensorFrame::default()
        };
        world.publish(&f).expect("publish the gate");
        assert_eq!(drain(agent.ticked()).expect("drain"), 1, "one wake-up");
        assert_eq!(agent.read().expect("read").stamp.tick, GATE_TICK);
        agent
            .answer_only(answer(GATE_TICK, 0, answer_flags::READY))
            .expect("gate answer");
        assert_eq!(drain(world.answered()).expect("drain"), 1, "one wake-up");
        let gate = world.receive().expect("receive").expect("a frame");
        assert_eq!(gate.answer.flags, answer_flags::READY);
        assert_eq!(gate.commands(), None, "a gate answer commands nothing");

        // Tick 7: every sensor in one frame, every command and the answer in one.
        f.stamp = Stamp {
            tick: 7,
            time_ns: 70_000_000,
        };
        f.jaw_force.force_n = 12.5;
        f.odometry.x_m = 1.25;
        f.status.rejected_commands = 3;
        world.publish(&f).expect("publish tick 7");
        assert_eq!(drain(agent.ticked()).expect("drain"), 1);
        assert_eq!(agent.read().expect("read"), f, "the whole frame arrives");
        assert_eq!(agent.read().expect("read"), f, "read again: the same frame");
        let c = Commands {
            base: BaseCommand {
                v_mps: 0.2,
                w_radps: -0.1,
            },
            ..Commands::default()
        };
        agent
            .send(
                &c,
                answer(7, 4, answer_flags::READY | answer_flags::AWAITING),
            )
            .expect("send");
        assert_eq!(drain(world.answered()).expect("drain"), 1);
        let got = world.receive().expect("receive").expect("a frame");
        assert_eq!(got.commands(), Some(&c));
        assert_eq!(got.answer.stamp.tick, 7);
        assert_eq!(got.answer.decision_seq, 4);
        assert_eq!(world.receive().expect("receive"), None, "nothing new");

        // A decision comes in: the answer is re-sent for tick 7 with its commands.
        agent
            .answer_only(answer(7, 5, answer_flags::READY))
            .expect("re-answer");
        let again = world.receive().expect("receive").expect("a frame");
        assert_eq!(again.commands(), Some(&c), "the tick's commands again");
        assert_eq!(again.answer.decision_seq, 5);
        assert_eq!(again.answer.flags, answer_flags::READY);

        // An answer for another tick than the commands' carries none.
        agent
            .answer_only(answer(8, 5, answer_flags::READY))
            .expect("answer tick 8");
        let other = world.receive().expect("receive").expect("a frame");
        assert_eq!(other.commands(), None);
    }
    assert_eq!(leftovers(&run), Vec::<String>::new(), "nothing left behind");
}
