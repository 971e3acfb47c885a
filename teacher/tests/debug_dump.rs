use manyhands_shared::PaperTask;
use manyhands_teacher::synth::{SynthOptions, synthesize};
use manyhands_teacher::signal;
#[test]
#[ignore]
fn dump() {
    let s = synthesize(SynthOptions { task: PaperTask::Task1, seed: 1, noise: 0.1 }).unwrap();
    let r = &s.log.right;
    let v = signal::velocity(r);
    let f = signal::smoothed_force(r);
    let rate = signal::rate(r, &f, 3);
    for (i, x) in r.iter().enumerate().step_by(3) {
        if x.t_ms > 1000.0 && x.t_ms < 10000.0 {
            println!("{:7.0} F {:6.2} rate {:7.2} |v| {:.4}", x.t_ms, f[i], rate[i], v[i].norm());
        }
    }
}
