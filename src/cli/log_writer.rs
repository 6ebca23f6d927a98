//! `epec serve`'s log writer: lines are appended to a buffer in memory, and a background
//! thread writes the buffer to stderr in batches, so that no request waits for stderr.
//!
//! A queue with one message per line (`tracing-appender`'s non-blocking writer, used
//! before) woke its thread for every line, and each wake-up was a thread switch per
//! request on a 2-core machine. Here the thread is woken only by the first line after a
//! batch was written; it then lets lines gather for [`GATHER`] and writes them all with
//! one call. A line is never split: the formatter hands each line over in one write,
//! which is taken whole or, when the buffer is full, dropped whole and counted.

use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

/// How long the writer lets lines gather after the first one: the longest a line waits
/// before it is written, apart from stderr's own time.
pub const GATHER: Duration = Duration::from_millis(10);

struct Shared {
    lines: Mutex<Vec<u8>>,
    /// Signalled by the first line into an empty buffer, and when the writer is closed.
    wake: Condvar,
    closing: AtomicBool,
    dropped: Arc<AtomicU64>,
    capacity_bytes: usize,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Vec<u8>> {
        // A panic while the buffer was held cannot leave it half-updated in a way that
        // matters (at worst part of one line): the log goes on.
        self.lines.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The writer (a `tracing_subscriber` `MakeWriter`); cheap to clone.
#[derive(Clone)]
pub struct BatchWriter {
    shared: Arc<Shared>,
}

/// Keeps the writing thread: dropping it writes out every line taken so far and stops
/// the thread.
pub struct BatchGuard {
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Told when the thread has written everything and ended.
    done: std::sync::mpsc::Receiver<()>,
}

/// The longest a closing writer waits for its last lines to be written: a stderr that
/// blocks for good (a pipe nobody reads) must not keep the service from stopping.
pub const CLOSE_WAIT: Duration = Duration::from_secs(2);

/// A writer to `out` that holds at most `capacity_bytes` of lines not yet written (more
/// are dropped and counted in the returned counter), and its guard.
///
/// # Errors
/// When the writing thread cannot be started.
pub fn batch_writer(
    out: impl Write + Send + 'static,
    capacity_bytes: usize,
) -> std::io::Result<(BatchWriter, BatchGuard, Arc<AtomicU64>)> {
    let dropped = Arc::new(AtomicU64::new(0));
    let shared = Arc::new(Shared {
        lines: Mutex::new(Vec::new()),
        wake: Condvar::new(),
        closing: AtomicBool::new(false),
        dropped: Arc::clone(&dropped),
        capacity_bytes,
    });
    let theirs = Arc::clone(&shared);
    let (finished, done) = std::sync::mpsc::channel();
    let thread = std::thread::Builder::new()
        .name("epec-log".into())
        .spawn(move || {
            write_batches(&theirs, out);
            let _ = finished.send(());
        })?;
    Ok((
        BatchWriter {
            shared: Arc::clone(&shared),
        },
        BatchGuard {
            shared,
            thread: Some(thread),
            done,
        },
        dropped,
    ))
}

fn write_batches(shared: &Shared, mut out: impl Write) {
    let mut batch = Vec::new();
    loop {
        let mut lines = shared.lock();
        while lines.is_empty() && !shared.closing.load(Ordering::Acquire) {
            lines = shared.wake.wait(lines).unwrap_or_else(|p| p.into_inner());
        }
        if !shared.closing.load(Ordering::Acquire) {
            // Let the lines of the next few milliseconds join this batch (a close cuts
            // the wait short).
            lines = shared
                .wake
                .wait_timeout_while(lines, GATHER, |_| !shared.closing.load(Ordering::Acquire))
                .map_or_else(|p| p.into_inner().0, |(g, _)| g);
        }
        std::mem::swap(&mut *lines, &mut batch);
        let closing = shared.closing.load(Ordering::Acquire);
        drop(lines);
        if !batch.is_empty() {
            // Nowhere is left to report a failing stderr: the lines are lost.
            let _ = out.write_all(&batch).and_then(|()| out.flush());
            batch.clear();
        }
        if closing && shared.lock().is_empty() {
            return;
        }
    }
}

impl Drop for BatchGuard {
    fn drop(&mut self) {
        {
            let _lines = self.shared.lock();
            self.shared.closing.store(true, Ordering::Release);
            self.shared.wake.notify_all();
        }
        // Joined only once it has said it is done; otherwise it is left to the process's
        // end.
        if self.done.recv_timeout(CLOSE_WAIT).is_ok()
            && let Some(t) = self.thread.take()
        {
            let _ = t.join();
        }
    }
}

/// One event's writer.
pub struct LineWriter<'a> {
    shared: &'a Shared,
    dropping: bool,
}

impl Write for LineWriter<'_> {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        if self.dropping {
            return Ok(data.len());
        }
        let mut lines = self.shared.lock();
        if lines.len().saturating_add(data.len()) > self.shared.capacity_bytes {
            drop(lines);
            self.dropping = true;
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            return Ok(data.len());
        }
        let was_empty = lines.is_empty();
        lines.extend_from_slice(data);
        drop(lines);
        if was_empty {
            self.shared.wake.notify_one();
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for BatchWriter {
    type Writer = LineWriter<'a>;

    fn make_writer(&'a self) -> LineWriter<'a> {
        LineWriter {
            shared: &self.shared,
            dropping: false,
        }
    }
}

/// Where `epec serve`'s lines go: the batch writer, or stderr directly when its thread
/// could not be started.
#[derive(Clone)]
pub enum Sink {
    /// Through [`BatchWriter`].
    Batched(BatchWriter),
    /// Straight to stderr, each line as it is logged.
    Stderr,
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for Sink {
    type Writer = tracing_subscriber::fmt::writer::EitherWriter<LineWriter<'a>, std::io::Stderr>;

    fn make_writer(&'a self) -> Self::Writer {
        use tracing_subscriber::fmt::writer::EitherWriter;
        match self {
            Sink::Batched(w) => EitherWriter::A(w.make_writer()),
            Sink::Stderr => EitherWriter::B(std::io::stderr()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `Write` into shared memory, counting its calls.
    #[derive(Clone, Default)]
    struct Sink(Arc<Mutex<(Vec<u8>, usize)>>);

    impl Write for Sink {
        fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
            let mut s = self.0.lock().expect("sink");
            s.0.extend_from_slice(data);
            s.1 += 1;
            Ok(data.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn line(w: &BatchWriter, text: &str) {
        use tracing_subscriber::fmt::MakeWriter;
        w.make_writer().write_all(text.as_bytes()).expect("write");
    }

    #[test]
    fn lines_arrive_whole_in_order_in_batches_and_all_of_them_at_the_close() {
        let sink = Sink::default();
        let (w, guard, dropped) = batch_writer(sink.clone(), 1 << 20).expect("writer");
        for i in 0..1000 {
            line(&w, &format!("line {i}\n"));
        }
        drop(guard);
        let (bytes, writes) = sink.0.lock().expect("sink").clone();
        let expected: String = (0..1000).map(|i| format!("line {i}\n")).collect();
        assert_eq!(String::from_utf8(bytes).expect("utf-8"), expected);
        // 1,000 lines taken in well under GATHER each time they find the writer asleep:
        // a write per line would be 1,000 writes.
        assert!(writes < 100, "{writes} writes for 1,000 lines");
        assert_eq!(dropped.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn closing_waits_for_a_stuck_stderr_only_so_long() {
        /// A sink that never returns from a write.
        struct Stuck;
        impl Write for Stuck {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                loop {
                    std::thread::park();
                }
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let (w, guard, _) = batch_writer(Stuck, 1 << 10).expect("writer");
        line(&w, "never written\n");
        std::thread::sleep(GATHER * 5);
        let started = std::time::Instant::now();
        drop(guard);
        let waited = started.elapsed();
        // CLOSE_WAIT, plus scheduling slack on a loaded machine; without the bound the
        // drop would never return and the test would hang.
        assert!(waited >= CLOSE_WAIT, "{waited:?}");
        assert!(waited < CLOSE_WAIT * 3, "{waited:?}");
    }

    #[test]
    fn a_full_buffer_drops_whole_lines_and_counts_them() {
        // The thread is held up by a sink that blocks until released, so the buffer fills.
        #[derive(Clone)]
        struct Gate(Arc<Mutex<Vec<u8>>>, Arc<std::sync::Barrier>);
        impl Write for Gate {
            fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
                self.1.wait();
                self.0.lock().expect("gate").extend_from_slice(data);
                Ok(data.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let barrier = Arc::new(std::sync::Barrier::new(2));
        let gate = Gate(Arc::default(), Arc::clone(&barrier));
        let (w, guard, dropped) = batch_writer(gate.clone(), 100).expect("writer");
        line(&w, "first\n");
        // The thread takes "first" as its batch and waits at the gate; the buffer is
        // empty again, 100 bytes large.
        std::thread::sleep(GATHER * 5);
        let ten = "0123456789abcdefghi\n"; // 20 bytes
        for _ in 0..7 {
            line(&w, ten);
        }
        // 5 lines of 20 bytes fill the 100; the other 2 are dropped whole.
        assert_eq!(dropped.load(Ordering::Relaxed), 2);
        barrier.wait(); // "first"
        barrier.wait(); // the 5 lines
        drop(guard);
        let text = String::from_utf8(gate.0.lock().expect("gate").clone()).expect("utf-8");
        assert_eq!(text, format!("first\n{}", ten.repeat(5)));
    }
}
