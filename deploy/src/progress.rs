//! Progress of long work: a bar on a terminal, plain lines otherwise (logs, CI).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Progress over `total` steps.
#[derive(Debug)]
pub struct Progress {
    bar: Option<ProgressBar>,
    what: String,
    total: u64,
    done: u64,
}

impl Progress {
    /// Starts; shows a bar only when stderr is a terminal.
    pub fn new(what: &str, total: u64) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            if let Ok(style) =
                ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(what.to_string());
            b
        });
        Progress {
            bar,
            what: what.to_string(),
            total,
            done: 0,
        }
    }

    /// One step done, with a note (`trial 3: success`).
    pub fn step(&mut self, note: &str) {
        self.done += 1;
        match &self.bar {
            Some(b) => {
                b.set_message(note.to_string());
                b.inc(1);
            }
            None => eprintln!("{} {}/{}: {note}", self.what, self.done, self.total),
        }
    }

    /// A line that stays (a failure's reason), printed above the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }

    /// Ends the bar.
    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}
