//! Background file writing: the simulator's per-frame files are handed to a few I/O threads so
//! the compute threads never wait for the disk.
//!
//! Every file is still written with [`behave_jobs::atomic_write`] (temporary file, `fsync`,
//! rename), so durability and atomicity are unchanged; only the waiting moves. An `fsync` costs
//! a few milliseconds and a frame has about 30 files, which on 2 cores used to block the compute
//! threads longer than computing the frame; concurrent `fsync`s also share journal commits
//! (about 1 ms per file with 4 in flight instead of 6 ms one at a time on ext4).
//!
//! Ordering: a [`Batch`] (one frame) runs its files in any order on any I/O thread and its
//! *final* job (the frame's completion marker, the person fit) only after all of them
//! succeeded, so a frame whose marker exists is complete. After a failure the marker is never
//! written and [`Writer::finish`] reports the first error.
//!
//! The I/O threads are plain OS threads outside rayon's pool: they sleep in `fsync` and use
//! little CPU, so they do not compete with the compute threads. The queue is bounded, so the
//! compute side blocks (instead of buffering without limit) when the disk falls behind.

use crate::error::{Result, SynthError};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// A unit of writing; returns the bytes it wrote.
pub type Job = Box<dyn FnOnce() -> Result<u64> + Send + 'static>;

/// Number of I/O threads.
pub const IO_THREADS: usize = 4;
/// Jobs that may wait in the queue (about two frames of files).
pub const QUEUE: usize = 64;

struct Shared {
    error: Mutex<Option<SynthError>>,
    failed: AtomicBool,
    bytes: AtomicU64,
}

impl Shared {
    fn fail(&self, e: SynthError) {
        self.failed.store(true, Ordering::SeqCst);
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(e);
        }
    }
    fn run(&self, job: Job) -> bool {
        match job() {
            Ok(b) => {
                self.bytes.fetch_add(b, Ordering::Relaxed);
                true
            }
            Err(e) => {
                self.fail(e);
                false
            }
        }
    }
}

/// The pool of I/O threads.
pub struct Writer {
    tx: Option<SyncSender<Job>>,
    threads: Vec<JoinHandle<()>>,
    shared: Arc<Shared>,
}

fn worker(rx: Arc<Mutex<Receiver<Job>>>, shared: Arc<Shared>) {
    loop {
        let job = match rx.lock() {
            Ok(r) => r.recv(),
            Err(_) => return,
        };
        let Ok(job) = job else { return };
        shared.run(job);
    }
}

impl Writer {
    /// Starts [`IO_THREADS`] threads.
    pub fn new() -> Result<Writer> {
        let (tx, rx) = sync_channel::<Job>(QUEUE);
        let rx = Arc::new(Mutex::new(rx));
        let shared = Arc::new(Shared {
            error: Mutex::new(None),
            failed: AtomicBool::new(false),
            bytes: AtomicU64::new(0),
        });
        let mut threads = Vec::new();
        for i in 0..IO_THREADS {
            let (rx, shared) = (rx.clone(), shared.clone());
            let t = std::thread::Builder::new()
                .name(format!("synth-io-{i}"))
                .spawn(move || worker(rx, shared))
                .map_err(|e| SynthError::Other(format!("starting an I/O thread: {e}")))?;
            threads.push(t);
        }
        Ok(Writer { tx: Some(tx), threads, shared })
    }

    /// Whether a job has failed (callers stop producing work).
    pub fn failed(&self) -> bool {
        self.shared.failed.load(Ordering::SeqCst)
    }

    fn submit(&self, job: Job) {
        let sent = self.tx.as_ref().map(|tx| tx.send(job));
        if !matches!(sent, Some(Ok(()))) {
            self.shared.fail(SynthError::Other("the I/O threads stopped".into()));
        }
    }

    /// A new batch (one frame's files).
    pub fn batch(&self) -> Batch<'_> {
        Batch {
            writer: self,
            state: Arc::new(BatchState {
                pending: AtomicUsize::new(1),
                ok: AtomicBool::new(true),
                last: Mutex::new(None),
                shared: self.shared.clone(),
            }),
        }
    }

    /// Waits for every job, stops the threads and returns the bytes written, or the first error.
    pub fn finish(mut self) -> Result<u64> {
        self.tx = None;
        for t in self.threads.drain(..) {
            if t.join().is_err() {
                self.shared.fail(SynthError::Other("an I/O thread panicked".into()));
            }
        }
        if let Some(e) = self.shared.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
        Ok(self.shared.bytes.load(Ordering::Relaxed))
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        self.tx = None;
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

struct BatchState {
    /// Jobs not yet finished, plus one until [`Batch::close`].
    pending: AtomicUsize,
    ok: AtomicBool,
    last: Mutex<Option<Job>>,
    shared: Arc<Shared>,
}

impl BatchState {
    /// One job (or the close) is done; to the last one, the final job if all went well.
    fn done(&self) -> Option<Job> {
        if self.pending.fetch_sub(1, Ordering::AcqRel) != 1 {
            return None;
        }
        let last = self.last.lock().ok().and_then(|mut l| l.take());
        last.filter(|_| self.ok.load(Ordering::Acquire))
    }
}

/// One frame's jobs: [`Batch::add`] any number, then [`Batch::close`] with the final one.
pub struct Batch<'a> {
    writer: &'a Writer,
    state: Arc<BatchState>,
}

impl Batch<'_> {
    /// Queues a job (blocks while the queue is full).
    pub fn add(&self, job: impl FnOnce() -> Result<u64> + Send + 'static) {
        self.state.pending.fetch_add(1, Ordering::AcqRel);
        let st = self.state.clone();
        self.writer.submit(Box::new(move || {
            let r = job();
            if r.is_err() {
                st.ok.store(false, Ordering::Release);
            }
            // Count before `done`, which may hand over the final job.
            let out = r.map(|b| {
                st.shared.bytes.fetch_add(b, Ordering::Relaxed);
                0
            });
            if let Some(last) = st.done() {
                st.shared.run(last);
            }
            out
        }));
    }

    /// Sets the job that runs once every added job has succeeded (on the I/O thread that
    /// finished last, or queued from here when all are already done).
    pub fn close(self, last: impl FnOnce() -> Result<u64> + Send + 'static) {
        if let Ok(mut l) = self.state.last.lock() {
            *l = Some(Box::new(last));
        }
        if let Some(job) = self.state.done() {
            self.writer.submit(job);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn final_job_runs_after_all_others_and_only_on_success() {
        let w = Writer::new().unwrap();
        let seen_at_final = Arc::new(AtomicUsize::new(usize::MAX));
        for _ in 0..3 {
            let b = w.batch();
            let done = Arc::new(AtomicUsize::new(0));
            for i in 0..10 {
                let d = done.clone();
                b.add(move || {
                    std::thread::sleep(std::time::Duration::from_millis(1 + i % 3));
                    d.fetch_add(1, Ordering::SeqCst);
                    Ok(5)
                });
            }
            let s = seen_at_final.clone();
            b.close(move || {
                s.fetch_min(done.load(Ordering::SeqCst), Ordering::SeqCst);
                Ok(1)
            });
        }
        // Every final job saw all 10 jobs of its batch finished.
        assert_eq!(w.finish().unwrap(), 3 * (10 * 5 + 1));
        assert_eq!(seen_at_final.load(Ordering::SeqCst), 10);

        let w = Writer::new().unwrap();
        let ran = Arc::new(AtomicBool::new(false));
        let b = w.batch();
        b.add(|| Err(SynthError::Other("disk full".into())));
        b.add(|| Ok(3));
        let r = ran.clone();
        b.close(move || {
            r.store(true, Ordering::SeqCst);
            Ok(0)
        });
        let e = w.finish().unwrap_err().to_string();
        assert!(e.contains("disk full"), "{e}");
        assert!(!ran.load(Ordering::SeqCst), "the marker was written after a failure");
    }
}
