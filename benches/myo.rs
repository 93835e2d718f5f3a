//! The armband's added latency: from a notification's arrival at the transport (the instant the
//! btleplug drain task would stamp it) to its two frames having been pushed into the
//! Featurizer on the console's side, through the same path the console uses: the transport's
//! queue, the driver on its own thread (duplicate check, decode, frame clock, rate monitor), the
//! driver's queue, `LiveArmband::ready` waking the consumer, `drain` (IMU held onto frames) and
//! `Featurizer::push`. A loopback transport stands in for btleplug (whose D-Bus and radio hops
//! come before the arrival stamp). Also the pure decode of one notification.
//! `cargo bench --bench myo`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::myo::protocol::{decode_emg, COMMAND_CHAR, CONTROL_SERVICE, EMG_CHARS, IMU_CHAR};
use myopilot::myo::transport::{Advert, LinkEvent, Transport, TransportError};
use myopilot::myo::{DriverConfig, LiveArmband};
use myopilot::signal::{Featurizer, FeaturizerConfig};
use std::hint::black_box;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant as StdInstant};
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};
use uuid::Uuid;

type Injector = Arc<Mutex<Option<UnboundedSender<LinkEvent>>>>;

struct Loopback {
    injector: Injector,
}

impl Transport for Loopback {
    async fn scan(&self, _w: Duration) -> Result<Vec<Advert>, TransportError> {
        Ok(vec![Advert {
            id: "loop".into(),
            mac: None,
            name: Some("loopback".into()),
            rssi: None,
            services: vec![CONTROL_SERVICE],
        }])
    }
    async fn connect(&self, _id: &str) -> Result<(), TransportError> {
        Ok(())
    }
    async fn discover(&self, _id: &str) -> Result<Vec<Uuid>, TransportError> {
        let mut v = vec![IMU_CHAR, COMMAND_CHAR];
        v.extend(EMG_CHARS);
        Ok(v)
    }
    async fn subscribe(&self, _id: &str, _c: Uuid) -> Result<(), TransportError> {
        Ok(())
    }
    async fn read(&self, _id: &str, _c: Uuid) -> Result<Vec<u8>, TransportError> {
        Err(TransportError::Other("not readable".into()))
    }
    async fn write(&self, _id: &str, _c: Uuid, _b: &[u8]) -> Result<(), TransportError> {
        Ok(())
    }
    async fn events(&self, _id: &str) -> Result<UnboundedReceiver<LinkEvent>, TransportError> {
        let (tx, rx) = unbounded_channel();
        *self.injector.lock().unwrap() = Some(tx);
        Ok(rx)
    }
    async fn disconnect(&self, _id: &str) -> Result<(), TransportError> {
        Ok(())
    }
}

fn bench(c: &mut Criterion) {
    // As the binary does at start (see `myopilot::alloc`).
    myopilot::alloc::keep_freed_memory();
    let bytes: [u8; 16] = [
        9, 13, 1, 254, 254, 254, 250, 2, 6, 233, 252, 253, 252, 254, 5, 2,
    ];
    c.bench_function("myo: decode one EMG notification", |b| {
        b.iter(|| decode_emg(black_box(&bytes)))
    });

    let injector: Injector = Arc::new(Mutex::new(None));
    let inj = injector.clone();
    let config = DriverConfig {
        scan_window: Duration::from_millis(1),
        // The bench's pauses between phases are not stalls.
        stall_resend: Duration::from_secs(3600),
        stall_drop: Duration::from_secs(7200),
        ..Default::default()
    };
    let mut live =
        LiveArmband::start_thread(
            config,
            move || async move { Ok(Loopback { injector: inj }) },
        );
    let tx = loop {
        if let Some(tx) = injector.lock().unwrap().clone() {
            break tx;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let mut featurizer = Featurizer::new(FeaturizerConfig::default()).unwrap();
    // Connection chatter out of the way first.
    std::thread::sleep(Duration::from_millis(50));
    let _ = live.drain();
    let mut k: u64 = 0;
    c.bench_function(
        "myo: notification arrival → frames in the Featurizer",
        |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    k += 1;
                    let mut value = bytes.to_vec();
                    value[0] = (k % 251) as u8; // never a duplicate
                    let start = StdInstant::now();
                    let _ = tx.send(LinkEvent::Notification {
                        uuid: EMG_CHARS[(k % 4) as usize],
                        value,
                        at: tokio::time::Instant::now(),
                    });
                    let mut got = 0;
                    while got < 2 {
                        rt.block_on(live.ready());
                        let batch = live.drain();
                        for f in &batch.frames {
                            black_box(featurizer.push(&f.frame));
                        }
                        got += batch.frames.len();
                    }
                    total += start.elapsed();
                }
                total
            })
        },
    );
    live.stop();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
