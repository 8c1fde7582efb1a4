//! The point stream: a source's records decoded into chunks by worker threads and delivered, in
//! file order, to one consumer through bounded channels.
//!
//! ```text
//!             pool (bounded, `buffers` empty chunks)
//!        ┌────────────────────────────────────────────┐
//!        v                                            │ returned after use
//!  decoder thread(s) ── results (bounded) ──> consumer (reorders by seq, calls `f`)
//! ```
//!
//! Memory in flight is at most `buffers` chunks whatever the file's size, because a decoder must
//! take an empty chunk from the pool before it decodes, and the consumer returns each chunk to the
//! pool once `f` is done with it. Decoders take the buffer *before* claiming a range, so every
//! claimed range has a buffer and the chunk the consumer waits for is always being decoded: no
//! deadlock, and the reorder window never exceeds `buffers`.
//!
//! With one decoding thread (`threads` 1, as `--threads 1` asks) there is no thread and no
//! channel: the caller's thread decodes each chunk into one buffer, then hands it to the
//! consumer, with the same guard and the same checks.

pub mod progress;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use std::path::Path;

use crossbeam_channel::{bounded, Receiver, Sender};

use crate::cloud::{Columns, PointChunk};
use crate::error::{Error, Result};
use crate::io::units::Scale;
use crate::io::{Access, Meta, OpenSequential, RangeDecoder, Source};
pub use progress::{set_stage, Progress};

/// Default points per chunk: 2^18. Measured on 25 M points (docs/performance.md): 2^18 reads
/// binary PLY at ≈240 M points/s in 21 MiB, 2^20 at ≈160 M points/s in 56 MiB, because a chunk
/// of 2^18 points (3 MiB of x, y, z) is still in cache when its consumer reads it. Per-chunk
/// overhead is already negligible at this size.
pub const DEFAULT_CHUNK_POINTS: usize = 1 << 18;

/// What to do with points whose coordinates are NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NonFinite {
    /// Drop them and count them (the default: photogrammetry exports sometimes hold a few).
    #[default]
    Skip,
    /// Fail on the first one.
    Reject,
}

/// How to stream a source.
#[derive(Debug, Clone)]
pub struct StreamOptions {
    /// Points per chunk.
    pub chunk_points: usize,
    /// Decoding threads for sources that decode in parallel; 1 decodes on the caller's thread.
    pub threads: usize,
    /// Chunks that may exist at once (in the pool, being decoded, queued, or with the consumer).
    /// At least `threads + 1`.
    pub buffers: usize,
    /// Optional columns to decode.
    pub columns: Columns,
    /// Policy for non-finite coordinates.
    pub nonfinite: NonFinite,
    /// Show a progress bar (only ever drawn when stderr is a terminal).
    pub progress: bool,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions::with_threads(default_threads())
    }
}

impl StreamOptions {
    /// Defaults for `threads` decoding threads.
    pub fn with_threads(threads: usize) -> Self {
        let threads = threads.max(1);
        StreamOptions {
            chunk_points: DEFAULT_CHUNK_POINTS,
            threads,
            buffers: threads + 1,
            columns: Columns::ALL,
            nonfinite: NonFinite::Skip,
            progress: false,
        }
    }

    /// Upper bound of the bytes held by chunk buffers.
    pub fn memory_bound_bytes(&self) -> usize {
        self.buffers * self.chunk_points * self.columns.bytes_per_point()
    }
}

/// The machine's parallelism, or 1 when unknown.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// What a completed stream saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamSummary {
    /// Points delivered to the consumer.
    pub points: u64,
    /// Records read from the file (points plus dropped non-finite ones).
    pub records: u64,
    /// Points dropped for a non-finite coordinate.
    pub nonfinite: u64,
    /// Chunks delivered.
    pub chunks: u64,
}

/// Streams every point of `source` to `f`, chunk by chunk, in file order.
///
/// `f` sees each chunk once; returning an error stops the stream and returns that error. Chunks
/// with no point left (all non-finite) are not delivered.
pub fn for_each_chunk<F>(
    source: &dyn Source,
    opts: &StreamOptions,
    mut f: F,
) -> Result<StreamSummary>
where
    F: FnMut(&PointChunk) -> Result<()>,
{
    let meta = source.meta();
    let threads = opts.threads.max(1);
    let buffers = opts.buffers.max(threads + 1);
    let columns = opts.columns.present_in(&meta.schema);
    let access = source.access(columns)?;
    let total = match &access {
        Access::Ranges { records, .. } => Some(*records),
        Access::Sequential(_) => meta.declared_points,
    };
    let progress = Progress::new(opts.progress, total);
    let decoding = Decoding::new(meta, opts, columns);

    // One decoding thread: decode where the chunks are consumed. A thread of its own would only
    // hand each chunk over through the channels, two thread switches a chunk; with small chunks
    // on a busy machine those waits (crossbeam spins, then yields the core) cost far more than
    // the decoding: the `las` fuzz target's LAS seed, read in chunks of 1–128 points, took
    // 14–19 ms a case, under 0.5 ms of it on a core.
    if threads == 1 {
        let mut sink = Sink::new(&progress, &mut f);
        let outcome = inline(access, &decoding, &mut sink).map(|()| sink.summary);
        progress.finish();
        return outcome;
    }
    parallel(access, &decoding, threads, buffers, &progress, &mut f)
}

/// What every decoding step of one stream needs: the chunk size, the columns, the origin the
/// chunks are decoded against, and the checks of a decoded chunk.
struct Decoding<'a> {
    chunk_points: usize,
    columns: Columns,
    decode_origin: [f64; 3],
    path: &'a Path,
    nonfinite: NonFinite,
    scale: Option<Scale>,
    origin: [f64; 3],
}

impl<'a> Decoding<'a> {
    fn new(meta: &'a Meta, opts: &StreamOptions, columns: Columns) -> Self {
        // A source in other units is decoded in the file's, then scaled (`io::units`).
        let scale = meta.scale;
        Decoding {
            chunk_points: opts.chunk_points.max(1),
            columns,
            decode_origin: scale.map_or(meta.origin, |s| s.decode_origin),
            path: meta.path.as_path(),
            nonfinite: opts.nonfinite,
            scale,
            origin: meta.origin,
        }
    }

    /// Empties `buf` for the chunk numbered `seq`.
    fn fresh(&self, buf: &mut PointChunk, seq: u64) {
        buf.clear();
        buf.origin = self.decode_origin;
        buf.seq = seq;
    }

    /// Checks a decoded chunk's coordinates where it was decoded, so the check runs in parallel,
    /// and scales it.
    fn finish(&self, mut chunk: PointChunk) -> Result<PointChunk> {
        if let Some((first, _)) = chunk.drop_nonfinite() {
            if self.nonfinite == NonFinite::Reject {
                return Err(Error::NonFinite {
                    path: self.path.into(),
                    index: chunk.first_record + first as u64,
                });
            }
        }
        if let Some(s) = &self.scale {
            s.apply(&mut chunk, self.origin);
        }
        Ok(chunk)
    }
}

/// The stream of several decoding threads (see the module docs): `threads` of them claiming
/// ranges, or one running the sequential decoder; the caller's thread consumes.
fn parallel<F>(
    access: Access<'_>,
    decoding: &Decoding<'_>,
    threads: usize,
    buffers: usize,
    progress: &Progress,
    f: &mut F,
) -> Result<StreamSummary>
where
    F: FnMut(&PointChunk) -> Result<()>,
{
    let (pool_tx, pool_rx) = bounded::<PointChunk>(buffers);
    for _ in 0..buffers {
        let empty = PointChunk {
            origin: decoding.decode_origin,
            ..PointChunk::default()
        };
        pool_tx
            .send(empty)
            .expect("invariant: the pool has room for every buffer");
    }
    let (res_tx, res_rx) = bounded::<(u64, Result<PointChunk>)>(buffers);
    let quit = AtomicBool::new(false);
    let next_range = AtomicU64::new(0);

    std::thread::scope(|s| {
        let worker = Worker {
            pool: pool_rx,
            results: res_tx,
            quit: &quit,
            decoding,
        };
        match access {
            Access::Ranges { records, decoder } => {
                for _ in 0..threads {
                    let (worker, next) = (worker.clone(), &next_range);
                    s.spawn(move || worker.ranges(decoder, records, next));
                }
            }
            Access::Sequential(open) => {
                let worker = worker.clone();
                s.spawn(move || worker.sequential(open));
            }
        }
        // The consumer holds only the receiving end, so the loop below ends once every decoder
        // has finished.
        drop(worker);
        let outcome = consume(res_rx, pool_tx, progress, f);
        quit.store(true, Ordering::Relaxed);
        progress.finish();
        outcome
    })
}

/// A decoding thread's ends of the pool and of the results, and what it decodes with.
#[derive(Clone)]
struct Worker<'s> {
    pool: Receiver<PointChunk>,
    results: Sender<(u64, Result<PointChunk>)>,
    quit: &'s AtomicBool,
    decoding: &'s Decoding<'s>,
}

impl Worker<'_> {
    /// Decodes ranges of `records` until none is left, an error, or the stream quits. It takes a
    /// buffer first, then claims the next range (see the module docs).
    fn ranges(self, decoder: &dyn RangeDecoder, records: u64, next: &AtomicU64) {
        let d = self.decoding;
        let nchunks = records.div_ceil(d.chunk_points as u64);
        while let Ok(mut buf) = self.pool.recv() {
            if self.quit.load(Ordering::Relaxed) {
                break;
            }
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= nchunks {
                break;
            }
            d.fresh(&mut buf, i);
            let start = i * d.chunk_points as u64;
            let n = (records - start).min(d.chunk_points as u64) as usize;
            let r = guard(d.path, || decoder.decode(start, n, d.columns, &mut buf))
                .and_then(|()| d.finish(buf));
            let failed = r.is_err();
            if self.results.send((i, r)).is_err() || failed {
                self.quit.store(true, Ordering::Relaxed);
                break;
            }
        }
    }

    /// Opens the sequential decoder and decodes its chunks in order until its end, an error, or
    /// the stream quits.
    fn sequential(self, open: OpenSequential<'_>) {
        let d = self.decoding;
        let mut decoder = match guard(d.path, open) {
            Ok(decoder) => decoder,
            Err(e) => {
                let _ = self.results.send((0, Err(e)));
                return;
            }
        };
        let mut seq = 0;
        while let Ok(mut buf) = self.pool.recv() {
            if self.quit.load(Ordering::Relaxed) {
                break;
            }
            d.fresh(&mut buf, seq);
            let r = match guard(d.path, || decoder.next_chunk(d.chunk_points, &mut buf)) {
                Ok(true) => d.finish(buf),
                Ok(false) => break,
                Err(e) => Err(e),
            };
            let failed = r.is_err();
            if self.results.send((seq, r)).is_err() || failed {
                break;
            }
            seq += 1;
        }
    }
}

/// Runs a decoder step, turning a panic inside it (a bug here, or an assertion in a decoding
/// crate reached by a malformed file) into an error naming the file, so that one bad file can
/// never bring down a long run with a panic.
pub(crate) fn guard<T>(path: &std::path::Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".into());
            Err(Error::malformed(path, format!("decoding failed: {msg}")))
        }
    }
}

/// Receives chunks, delivers them in `seq` order, and returns their buffers to the pool. Errors
/// are ordered too, so the error reported is the first in file order whatever the threads did.
/// Takes the channel ends by value: dropping them on return (also on error) is what releases
/// blocked decoders.
fn consume<F>(
    results: crossbeam_channel::Receiver<(u64, Result<PointChunk>)>,
    pool: crossbeam_channel::Sender<PointChunk>,
    progress: &Progress,
    f: &mut F,
) -> Result<StreamSummary>
where
    F: FnMut(&PointChunk) -> Result<()>,
{
    let mut sink = Sink::new(progress, f);
    let mut pending: BTreeMap<u64, Result<PointChunk>> = BTreeMap::new();
    let mut want = 0u64;
    for (seq, result) in results.iter() {
        pending.insert(seq, result);
        while let Some(result) = pending.remove(&want) {
            let chunk = result?;
            want += 1;
            sink.deliver(&chunk)?;
            // The pool is gone only when decoders have quit; the buffer is then simply freed.
            let _ = pool.send(chunk);
        }
    }
    // Decoders stop at their first error, so later chunks may wait for a seq that never comes:
    // the first pending error in file order is the answer.
    if let Some((_, Err(e))) = pending.into_iter().find(|(_, r)| r.is_err()) {
        return Err(e);
    }
    Ok(sink.summary)
}

/// Where decoded chunks go: to `f`, in order, counted.
struct Sink<'a, F> {
    summary: StreamSummary,
    progress: &'a Progress,
    f: &'a mut F,
}

impl<'a, F> Sink<'a, F>
where
    F: FnMut(&PointChunk) -> Result<()>,
{
    fn new(progress: &'a Progress, f: &'a mut F) -> Self {
        Sink {
            summary: StreamSummary::default(),
            progress,
            f,
        }
    }

    /// Hands the next chunk to `f` (unless no point is left in it) and counts it.
    fn deliver(&mut self, chunk: &PointChunk) -> Result<()> {
        let summary = &mut self.summary;
        summary.records += chunk.records;
        summary.nonfinite += chunk.records - chunk.len() as u64;
        if !chunk.is_empty() {
            summary.points += chunk.len() as u64;
            summary.chunks += 1;
            (self.f)(chunk)?;
        }
        self.progress.advance(chunk.records);
        Ok(())
    }
}

/// The stream of one decoding thread, on the caller's: each chunk decoded into the one buffer
/// (guarded, and checked by [`Decoding::finish`] as the threads check theirs), then delivered;
/// the first error ends it.
fn inline<F>(access: Access<'_>, d: &Decoding<'_>, sink: &mut Sink<'_, F>) -> Result<()>
where
    F: FnMut(&PointChunk) -> Result<()>,
{
    let mut buf = PointChunk::default();
    let mut seq = 0u64;
    match access {
        Access::Ranges { records, decoder } => {
            let mut start = 0u64;
            while start < records {
                d.fresh(&mut buf, seq);
                let n = (records - start).min(d.chunk_points as u64) as usize;
                guard(d.path, || decoder.decode(start, n, d.columns, &mut buf))?;
                buf = d.finish(buf)?;
                sink.deliver(&buf)?;
                start += n as u64;
                seq += 1;
            }
        }
        Access::Sequential(open) => {
            let mut decoder = guard(d.path, open)?;
            loop {
                d.fresh(&mut buf, seq);
                if !guard(d.path, || decoder.next_chunk(d.chunk_points, &mut buf))? {
                    break;
                }
                buf = d.finish(buf)?;
                sink.deliver(&buf)?;
                seq += 1;
            }
        }
    }
    Ok(())
}

/// Points a stage can read, in input order: a whole source decoded from its file, or what an
/// earlier stage kept (the cleaning's monument).
pub trait PointSet {
    /// The file the points come from (for messages).
    fn path(&self) -> &std::path::Path;
    /// Whether reading the points decodes the input file.
    fn decodes_input(&self) -> bool;
    /// Hands every point to `f`, chunk by chunk in input order; returns the points delivered.
    fn for_each(&self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64>;
}

/// Every point of a source, x, y and z only, decoded from its file at each read.
pub struct Streamed<'a> {
    /// The source.
    pub source: &'a dyn Source,
    /// How to stream it (its columns are ignored: x, y, z only).
    pub opts: &'a StreamOptions,
}

impl PointSet for Streamed<'_> {
    fn path(&self) -> &std::path::Path {
        &self.source.meta().path
    }

    fn decodes_input(&self) -> bool {
        true
    }

    fn for_each(&self, f: &mut dyn FnMut(&PointChunk) -> Result<()>) -> Result<u64> {
        let mut o = self.opts.clone();
        o.columns = Columns::XYZ;
        Ok(for_each_chunk(self.source, &o, f)?.points)
    }
}
