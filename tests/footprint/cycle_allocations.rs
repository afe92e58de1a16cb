//! No allocation per cycle after warm-up: the daemon's control cycle (deadlines, its own
//! current-thread runtime, read budget timer, validation, supervisor, controller, status
//! word, metrics, snapshot hand-off, log queue) runs 10,000 cycles at 1 kHz against the
//! simulated PLC, and a counting global allocator (`allocation-counter`, per thread)
//! must see zero allocations on the cycle thread.
//!
//! Two tests: the daemon's own link, `plc::Session`, over real Modbus TCP on loopback to
//! the simulated PLC's server (`sim::SimServer`, on a thread and runtime of its own, as a
//! real PLC is another machine), which is what the daemon runs; and the cycle alone with an
//! in-memory link sharing the simulated PLC's register image, which isolates the cycle
//! core from the network.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use antisway::daemon::core::CycleCore;
use antisway::daemon::cycle::CycleRunner;
use antisway::daemon::link::{session_settings, LinkError, LinkErrorKind, PlcLink};
use antisway::daemon::publish::{daemon_metrics, handoff, CycleSink, HandoffOut};
use antisway::plc::{Block, IoPlan, PlcInputs, PlcOutputs, RegisterImage, Session};
use antisway::settings::Settings;
use antisway::settings::SimSettings;
use antisway::sim::{ServerStats, SimServer, SimulatedPlc};
use antisway::telemetry::{Metrics, Readiness};

/// The PLC's register image, shared with the simulated PLC's thread.
struct ImageLink {
    image: Arc<Mutex<RegisterImage>>,
    plan: IoPlan,
    blocks: Vec<Block>,
}

/// The cycle thread's sink (metrics, readiness, snapshot hand-off) as the daemon makes it.
fn cycle_sink(period: Duration) -> (CycleSink, Arc<Metrics>, HandoffOut) {
    let metrics = Arc::new(daemon_metrics(period).unwrap());
    let readiness = Arc::new(Readiness::new(Duration::from_millis(100)));
    let (into, out) = handoff(metrics.clone());
    let sink = CycleSink::new(period, metrics.clone(), readiness, into, Some(12_000), 0);
    (sink, metrics, out)
}

impl ImageLink {
    fn new(image: Arc<Mutex<RegisterImage>>, plan: IoPlan) -> Self {
        let blocks = plan.new_read_blocks();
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
    // Process-wide measurement: no other test of this binary beside it (main.rs).
    let _alone = crate::alone();
    let mut s = Settings::default();
    s.cycle.period_ms = 1.0;
    s.sim.control_word = 1; // enable: the controller runs ACTIVE
    let scenario = antisway::sim::SimConfig::from_settings(&s)
        .scenario()
        .unwrap();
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
    let plan = IoPlan::new(&s.plc.map).unwrap();
    let core = CycleCore::new(&s).unwrap();
    let cycle = std::thread::spawn(move || {
        let (sink, metrics, out) = cycle_sink(period);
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
        "in-memory link: cycles {cycles}, faulted {}, overruns {}, allocations in the measured 10,000: {} ({} bytes)",
        summary.stats.faulted, summary.stats.overruns, info.count_total, info.bytes_total
    );
    assert_eq!(cycles, 11_000);
    assert_eq!(
        (info.count_total, info.bytes_total),
        (0, 0),
        "allocations on the cycle thread after warm-up: {info:?}"
    );
    assert!(summary.bypass_written);
}

/// The simulated PLC's Modbus TCP server on a free loopback port, on a thread with a
/// runtime of its own; stopped (and joined) by sending on the returned channel.
fn sim_server(
    s: &Settings,
) -> (
    std::net::SocketAddr,
    antisway::sim::SimHandle,
    tokio::sync::oneshot::Sender<()>,
    std::thread::JoinHandle<()>,
) {
    let settings = SimSettings {
        bind: "127.0.0.1:0".into(),
        ..s.sim.clone()
    };
    let scenario = antisway::sim::SimConfig::from_settings(s)
        .scenario()
        .unwrap();
    let map = s.plc.map.clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let server = SimServer::bind(&settings, &scenario, &map).await.unwrap();
            ready_tx
                .send((server.local_addr(), server.handle()))
                .unwrap();
            server
                .run(async move {
                    let _ = stop_rx.await;
                })
                .await
                .unwrap();
        });
    });
    let (addr, handle) = ready_rx.recv().unwrap();
    (addr, handle, stop_tx, thread)
}

#[test]
fn ten_thousand_cycles_over_modbus_tcp_allocate_nothing_on_the_cycle_thread() {
    // Process-wide measurement: no other test of this binary beside it (main.rs).
    let _alone = crate::alone();
    let mut s = Settings::default();
    s.cycle.period_ms = 1.0;
    s.sim.control_word = 1; // enable: the controller runs ACTIVE
    let (addr, sim, stop_sim, sim_thread) = sim_server(&s);

    s.plc.address = addr.to_string();
    // What is measured is the steady state, not the machine's scheduling: a generous
    // timeout and read budget keep a stall of this shared test host from becoming an error
    // path (whose log message allocates by design); the timing is the bench's subject.
    s.plc.request_timeout_ms = 500.0;
    let session = Session::new(session_settings(&s.plc), &s.plc.map).unwrap();
    let requests_per_cycle = (session.plan().reads().len() + session.plan().writes().len()) as u64;
    let period = Duration::from_millis(1);
    let core = CycleCore::new(&s).unwrap();
    let cycle = std::thread::spawn(move || {
        let (sink, metrics, out) = cycle_sink(period);
        let stop = Arc::new(AtomicBool::new(false));
        let budget = Duration::from_millis(250);
        let mut runner =
            CycleRunner::new(session, core, sink, period, budget, Instant::now(), stop).unwrap();
        runner.run(Some(1_000)); // warm-up: connect, first good cycle, mode changes
        let mut served: [ServerStats; 2] = Default::default();
        let info = allocation_counter::measure(|| {
            served[0] = sim.stats();
            runner.run(Some(10_000));
            served[1] = sim.stats();
        });
        let summary = runner.shutdown(Duration::from_millis(50));
        drop(out);
        (info, summary, metrics.cycles(), served)
    });
    let (info, summary, cycles, [before, after]) = cycle.join().unwrap();
    let _ = stop_sim.send(());
    sim_thread.join().unwrap();
    let requests = after.requests - before.requests;
    eprintln!(
        "over Modbus TCP: cycles {cycles}, faulted {}, overruns {}, requests served in the measured 10,000: {requests} ({} exceptions), connections {}; allocations on the cycle thread: {} ({} bytes)",
        summary.stats.faulted,
        summary.stats.overruns,
        after.exceptions - before.exceptions,
        after.connections,
        info.count_total,
        info.bytes_total
    );
    assert_eq!(cycles, 11_000);
    // Every measured cycle read and wrote through the server, on the one connection.
    assert_eq!(requests, 10_000 * requests_per_cycle);
    assert_eq!(after.exceptions, 0);
    assert_eq!(after.connections, 1);
    assert_eq!(
        (info.count_total, info.bytes_total),
        (0, 0),
        "allocations on the cycle thread after warm-up: {info:?}"
    );
    assert!(summary.bypass_written);
}
