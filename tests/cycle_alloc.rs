//! No allocation per cycle after warm-up: the daemon's control cycle (pacer, its own
//! current-thread runtime, read budget timer, validation, supervisor, controller, status
//! word, metrics, snapshot hand-off, log queue) runs 10,000 cycles at 1 kHz against the
//! simulated PLC, and a counting global allocator (`allocation-counter`, per thread)
//! must see zero allocations on the cycle thread.
//!
//! The simulated PLC runs on a thread of its own (as a real PLC does) and shares its
//! register image with the link under test, which copies the read spans into buffers
//! allocated once. The Modbus TCP client is not in this loop: tokio-modbus allocates per
//! request (boxed futures, the response's `Vec`), see docs/daemon.md.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use antisway::daemon::core::CycleCore;
use antisway::daemon::cycle::CycleRunner;
use antisway::daemon::link::{LinkError, LinkErrorKind, PlcLink};
use antisway::daemon::publish::{daemon_metrics, handoff, CycleSink};
use antisway::plc::{Block, Plan, PlcInputs, PlcOutputs, RegisterImage};
use antisway::settings::Settings;
use antisway::sim::SimulatedPlc;
use antisway::telemetry::Readiness;

/// The PLC's register image, shared with the simulated PLC's thread.
struct ImageLink {
    image: Arc<Mutex<RegisterImage>>,
    plan: Plan,
    blocks: Vec<Block>,
}

impl ImageLink {
    fn new(image: Arc<Mutex<RegisterImage>>, plan: Plan) -> Self {
        let blocks = plan
            .reads()
            .iter()
            .map(|r| {
                if r.kind.is_bit() {
                    Block::Bits(Vec::with_capacity(usize::from(r.count)))
                } else {
                    Block::Words(Vec::with_capacity(usize::from(r.count)))
                }
            })
            .collect();
        Self {
            image,
            plan,
            blocks,
        }
    }

    fn fail(kind: LinkErrorKind) -> LinkError {
        LinkError::new(kind, "image")
    }
}

impl PlcLink for ImageLink {
    async fn read(&mut self) -> Result<PlcInputs, LinkError> {
        let image = self
            .image
            .lock()
            .map_err(|_| Self::fail(LinkErrorKind::Unreachable))?;
        for (span, block) in self.plan.reads().iter().zip(self.blocks.iter_mut()) {
            let ok = match block {
                Block::Words(w) => image
                    .read_words(span.unit_id, span.kind, span.start, span.count)
                    .map(|src| {
                        w.clear();
                        w.extend_from_slice(src);
                    }),
                Block::Bits(b) => image
                    .read_bits(span.unit_id, span.kind, span.start, span.count)
                    .map(|src| {
                        b.clear();
                        b.extend_from_slice(src);
                    }),
            };
            ok.ok_or_else(|| Self::fail(LinkErrorKind::Exception))?;
        }
        self.plan
            .decode_inputs(&self.blocks)
            .map_err(|_| Self::fail(LinkErrorKind::Decode))
    }

    async fn write(&mut self, out: &PlcOutputs) -> Result<(), LinkError> {
        let mut image = self
            .image
            .lock()
            .map_err(|_| Self::fail(LinkErrorKind::Unreachable))?;
        self.plan
            .encode_outputs_into(out, &mut image)
            .map_err(|_| Self::fail(LinkErrorKind::Decode))
    }

    fn is_connected(&self) -> bool {
        true
    }

    fn reconnects(&self) -> u64 {
        0
    }
}

#[test]
fn ten_thousand_warm_cycles_allocate_nothing_on_the_cycle_thread() {
    let mut s = Settings::default();
    s.cycle.period_ms = 1.0;
    s.sim.control_word = 1; // enable: the controller runs ACTIVE
    let scenario = s.sim_config().scenario().unwrap();
    let mut plc = SimulatedPlc::new(&scenario, &s.plc.map, &s.sim).unwrap();
    let mut image = plc.new_image();
    plc.scan(&mut image);
    let image = Arc::new(Mutex::new(image));

    // The simulated PLC in real time on its own thread.
    let done = Arc::new(AtomicBool::new(false));
    let sim = {
        let (image, done) = (image.clone(), done.clone());
        std::thread::spawn(move || {
            let step = Duration::from_secs_f64(plc.physics_step());
            let t0 = Instant::now();
            let mut n = 0u32;
            while !done.load(Ordering::Relaxed) {
                if let Ok(mut img) = image.lock() {
                    if plc.scan_due() {
                        plc.scan(&mut img);
                    }
                    plc.physics_step_once();
                }
                n += 1;
                if let Some(wait) = (t0 + step * n).checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
        })
    };

    let period = Duration::from_millis(1);
    let plan = Plan::new(&s.plc.map).unwrap();
    let core = CycleCore::new(&s).unwrap();
    let cycle = std::thread::spawn(move || {
        let metrics = Arc::new(daemon_metrics(period).unwrap());
        let readiness = Arc::new(Readiness::new(Duration::from_millis(100)));
        let (into, out) = handoff(metrics.clone());
        let sink = CycleSink::new(period, metrics.clone(), readiness, into, Some(12_000), 0);
        let stop = Arc::new(AtomicBool::new(false));
        let link = ImageLink::new(image, plan);
        let budget = Duration::from_millis(25);
        let mut runner =
            CycleRunner::new(link, core, sink, period, budget, Instant::now(), stop).unwrap();
        runner.run(Some(1_000)); // warm-up: connect, first good cycle, mode changes
        let info = allocation_counter::measure(|| {
            runner.run(Some(10_000));
        });
        let summary = runner.shutdown(Duration::from_millis(50));
        drop(out);
        (info, summary, metrics.cycles())
    });
    let (info, summary, cycles) = cycle.join().unwrap();
    done.store(true, Ordering::Relaxed);
    sim.join().unwrap();
    eprintln!(
        "cycles {cycles}, faulted {}, overruns {}, allocations in the measured 10,000: {} ({} bytes)",
        summary.stats.faulted, summary.stats.overruns, info.count_total, info.bytes_total
    );
    assert_eq!(cycles, 11_000);
    assert_eq!(
        info.count_total, 0,
        "allocations on the cycle thread after warm-up: {info:?}"
    );
    assert!(summary.bypass_written);
}
