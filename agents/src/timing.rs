//! Stage timing without a clock in the algorithm: pure code marks stage boundaries on a
//! [`StageTimer`]; the process adapter decides what a mark costs (a monotonic clock read, or nothing).

/// Receives "stage `stage` has just ended" marks.
pub trait StageTimer {
    fn lap(&mut self, stage: usize);
    /// Time spent in each stage so far (ns); zeros for timers that do not measure.
    fn stages_ns(&self) -> [u64; 4] {
        [0; 4]
    }
}

/// Ignores every mark: for tests and batch runs that do not measure.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoTimer;

impl StageTimer for NoTimer {
    fn lap(&mut self, _stage: usize) {}
}

/// Measures each stage with a monotonic clock given as a function returning nanoseconds.
#[derive(Debug)]
pub struct ClockTimer<F: FnMut() -> u64> {
    now_ns: F,
    last: u64,
    pub stage_ns: [u64; 4],
    /// An artificial delay added to one stage (scenario `compute_delay_ms`): (stage, duration).
    delay: Option<(usize, std::time::Duration)>,
}

impl<F: FnMut() -> u64> ClockTimer<F> {
    pub fn start(mut now_ns: F) -> Self {
        let last = now_ns();
        Self {
            now_ns,
            last,
            stage_ns: [0; 4],
            delay: None,
        }
    }

    /// Makes `stage` take `delay` longer (the adapter sleeps before the stage's mark), so a
    /// known extra compute time shows where the measurements say it should.
    pub fn with_delay(mut self, stage: usize, delay: std::time::Duration) -> Self {
        self.delay = (!delay.is_zero()).then_some((stage, delay));
        self
    }
}

impl<F: FnMut() -> u64> StageTimer for ClockTimer<F> {
    fn lap(&mut self, stage: usize) {
        if let Some((s, d)) = self.delay
            && s == stage
        {
            std::thread::sleep(d);
        }
        let now = (self.now_ns)();
        if let Some(slot) = self.stage_ns.get_mut(stage) {
            *slot += now.saturating_sub(self.last);
        }
        self.last = now;
    }

    fn stages_ns(&self) -> [u64; 4] {
        self.stage_ns
    }
}
