//! The bench's yardstick (`antisway run --bench-seconds N`): a bare tokio-modbus client doing
//! the daemon's I/O (the read plan's requests, then one write-multiple of the output block)
//! on the same kind of thread (current-thread runtime, same real-time settings, same
//! absolute deadlines), with no validation, controller, metrics or hand-off. The daemon's
//! cycle latency divided by this one's is what the daemon's own work and scheduling cost.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use tokio_modbus::client::{Client, Context};
use tokio_modbus::prelude::{Request, Slave};

use antisway::daemon::deadlines::{wait_until, Deadlines};
use antisway::daemon::realtime;
use antisway::plc::io_plan::IoPlan;
use antisway::plc::modbus::RegisterKind;
use antisway::plc::PlcOutputs;
use antisway::settings::Settings;

/// What the bare loop measured.
#[derive(Debug, Clone, Default)]
pub struct Baseline {
    /// Read start -> write acknowledged, per cycle [s].
    pub latency: Vec<f64>,
    /// Cycles whose request failed (counted, not timed).
    pub failed: u64,
    /// Cycles that ended after the next deadline.
    pub overruns: u64,
}

/// Runs the bare loop against `settings.plc.address` for `duration` at the cycle period,
/// on a thread of its own. Writes the bypass outputs (status 0, command 0).
pub fn run(settings: &Settings, duration: Duration) -> Result<Baseline, String> {
    let plan = IoPlan::new(&settings.plc.map).map_err(|e| e.to_string())?;
    let cycle = settings.cycle.clone();
    let address = settings.plc.address.clone();
    let period = settings.cycle.wall_period();
    let timeout = Duration::from_secs_f64(settings.plc.request_timeout_ms / 1000.0);
    let writes = plan
        .encode_outputs(&PlcOutputs::default())
        .map_err(|e| e.to_string())?;
    std::thread::Builder::new()
        .name("antisway-bare".into())
        .spawn(move || {
            realtime::apply_to_current_thread(&cycle);
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| e.to_string())?;
            rt.block_on(async {
                let addr = tokio::net::lookup_host(address.as_str())
                    .await
                    .map_err(|e| e.to_string())?
                    .next()
                    .ok_or("no address")?;
                let stream = tokio::net::TcpStream::connect(addr)
                    .await
                    .map_err(|e| e.to_string())?;
                stream.set_nodelay(true).map_err(|e| e.to_string())?;
                let unit = plan.placed().first().map_or(1, |p| p.unit_id);
                let mut ctx = tokio_modbus::client::tcp::attach_slave(stream, Slave(unit));
                let n = (duration.as_secs_f64() / period.as_secs_f64()).ceil() as usize;
                let mut out = Baseline {
                    latency: Vec::with_capacity(n + 1),
                    ..Baseline::default()
                };
                let stop = AtomicBool::new(false);
                let t0 = Instant::now();
                let mut deadlines = Deadlines::new(t0, period);
                let mut last_end = t0;
                while last_end.saturating_duration_since(t0) < duration {
                    let d = deadlines.next(last_end);
                    if d.skipped > 0 {
                        out.overruns += 1;
                    }
                    wait_until(d.at, &stop);
                    let start = Instant::now();
                    let ok = tokio::time::timeout(timeout, one(&mut ctx, &plan, &writes))
                        .await
                        .is_ok_and(|r| r);
                    last_end = Instant::now();
                    if ok {
                        out.latency.push((last_end - start).as_secs_f64());
                    } else {
                        out.failed += 1;
                    }
                }
                Ok(out)
            })
        })
        .map_err(|e| e.to_string())?
        .join()
        .map_err(|_| "the bare loop's thread panicked".to_owned())?
}

async fn one(
    ctx: &mut Context,
    plan: &IoPlan,
    writes: &[antisway::plc::modbus::WriteBlock],
) -> bool {
    for r in plan.reads() {
        let req = match r.kind {
            RegisterKind::Holding => Request::ReadHoldingRegisters(r.start, r.count),
            RegisterKind::Input => Request::ReadInputRegisters(r.start, r.count),
            RegisterKind::Coil => Request::ReadCoils(r.start, r.count),
            RegisterKind::DiscreteInput => Request::ReadDiscreteInputs(r.start, r.count),
        };
        if !matches!(ctx.call(req).await, Ok(Ok(_))) {
            return false;
        }
    }
    for w in writes {
        let req = match &w.data {
            antisway::plc::modbus::Block::Words(words) => {
                Request::WriteMultipleRegisters(w.start, std::borrow::Cow::Borrowed(words))
            }
            antisway::plc::modbus::Block::Bits(bits) => {
                Request::WriteMultipleCoils(w.start, std::borrow::Cow::Borrowed(bits))
            }
        };
        if !matches!(ctx.call(req).await, Ok(Ok(_))) {
            return false;
        }
    }
    true
}
