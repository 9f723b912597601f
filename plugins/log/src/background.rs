//! The MCAP writer on a thread of its own, so that chunk compression (zstd, most of a logged
//! step's cost) runs beside the simulation instead of in its step.
//!
//! The step thread encodes each message (JSON) into a batch, with its header, and hands full
//! batches to the writer thread through a bounded queue (at most [`QUEUE_BATCHES`] batches in
//! flight, so memory stays bounded and a slow disk slows the run down instead of filling the
//! memory). Schemas and channels are registered with the ids the step thread assigns, so nothing
//! waits for an answer. The writer thread makes exactly the calls the step thread would have
//! made, in the same order: the file is the same, byte for byte.
//!
//! A chunk closed by simulated time ([`Background::close_chunk`]) is written and flushed to the
//! file by the writer thread, which acknowledges it; the step thread waits for that
//! acknowledgement only at the next close, so the writer is never more than one chunk period
//! behind, and a killed process loses at most two periods of simulated time.
//!
//! Errors keep the recorder's rules: the first one wins, messages after it are skipped (the
//! step thread sees a shared flag and stops encoding), registrations are still attempted, and
//! [`Background::finish`] finishes the file as far as it can and returns the first error.

use crate::LogError;
use mcap::records::MessageHeader;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

/// A batch is handed over once it holds this many bytes.
const BATCH_BYTES: usize = 64 * 1024;
/// Batches queued for the writer thread before the step thread waits.
const QUEUE_BATCHES: usize = 8;
/// Bytes of a message's header in a batch: channel, sequence, log time, publish time, length.
const HEADER_BYTES: usize = 2 + 4 + 8 + 8 + 4;

/// What the step thread asks the writer thread to do, in order.
enum Job {
    Schema {
        id: u16,
        name: String,
        encoding: &'static str,
        data: Vec<u8>,
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: String,
        encoding: &'static str,
    },
    /// Encoded messages: [`HEADER_BYTES`] of header, then the payload, one after the other.
    Messages(Vec<u8>),
    /// End the current chunk and flush the file, then acknowledge.
    CloseChunk,
    /// An error of the step thread (a message it could not encode): it counts as the first
    /// error if none came before, like a write error.
    Fail(LogError),
}

/// The writer thread's side.
struct WriterThread<W: Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    path: PathBuf,
    error: Option<LogError>,
    failed: Arc<AtomicBool>,
    /// One message per [`Job::CloseChunk`] done (or skipped after an error).
    closed: Sender<()>,
}

impl<W: Write + std::io::Seek> WriterThread<W> {
    fn keep(&mut self, result: mcap::McapResult<u16>) {
        if let Err(source) = result {
            self.fail(LogError::Write { path: self.path.clone(), source });
        }
    }

    fn fail(&mut self, e: LogError) {
        if self.error.is_none() {
            self.error = Some(e);
            self.failed.store(true, Ordering::Relaxed);
        }
    }

    fn run(&mut self, jobs: &Receiver<Job>) {
        let no_metadata = BTreeMap::new();
        for job in jobs {
            match job {
                Job::Schema { id, name, encoding, data } => {
                    let result = self.writer.add_schema_with_id(id, &name, encoding, &data);
                    self.keep(result);
                }
                Job::Channel { id, schema_id, topic, encoding } => {
                    let result =
                        self.writer.add_channel_with_id(id, schema_id, &topic, encoding, &no_metadata);
                    self.keep(result);
                }
                Job::Messages(batch) => self.write_batch(&batch),
                Job::CloseChunk => {
                    if self.error.is_none()
                        && let Err(source) = self.writer.flush()
                    {
                        self.fail(LogError::Write { path: self.path.clone(), source });
                    }
                    // The step thread may have stopped waiting (it is finishing): no one to tell.
                    let _ = self.closed.send(());
                }
                Job::Fail(e) => self.fail(e),
            }
        }
    }

    fn write_batch(&mut self, batch: &[u8]) {
        let mut rest = batch;
        while self.error.is_none() && rest.len() >= HEADER_BYTES {
            let (header, len) = decode_header(&rest[..HEADER_BYTES]);
            let (data, next) = rest[HEADER_BYTES..].split_at(len);
            if let Err(source) = self.writer.write_to_known_channel(&header, data) {
                self.fail(LogError::Write { path: self.path.clone(), source });
            }
            rest = next;
        }
    }

    /// Summary, index and flush; the first error of the run wins.
    fn finish(mut self) -> Result<(), LogError> {
        let finished = self.writer.finish();
        let flushed = self.writer.into_inner().flush();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        finished.map_err(|source| LogError::Write { path: self.path.clone(), source })?;
        flushed.map_err(|source| LogError::Flush { path: self.path.clone(), source })
    }
}

fn decode_header(b: &[u8]) -> (MessageHeader, usize) {
    let u64_at = |at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("eight bytes"));
    let header = MessageHeader {
        channel_id: u16::from_le_bytes([b[0], b[1]]),
        sequence: u32::from_le_bytes(b[2..6].try_into().expect("four bytes")),
        log_time: u64_at(6),
        publish_time: u64_at(14),
    };
    (header, u32::from_le_bytes(b[22..26].try_into().expect("four bytes")) as usize)
}

/// The step thread's handle on the writer thread.
pub(crate) struct Background {
    jobs: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<Result<(), LogError>>>,
    batch: Vec<u8>,
    failed: Arc<AtomicBool>,
    path: PathBuf,
    /// Acknowledgements of [`Job::CloseChunk`] (in a mutex only to make the recorder `Sync`, as
    /// a resource must be).
    closed: Mutex<Receiver<()>>,
    /// Whether a close was sent and not yet acknowledged.
    close_pending: bool,
}

impl Background {
    /// Moves `writer` (with its run info and first registrations already written) to a new
    /// thread.
    pub(crate) fn spawn<W>(writer: mcap::Writer<W>, path: PathBuf) -> Result<Self, LogError>
    where
        W: Write + std::io::Seek + Send + 'static,
    {
        let failed = Arc::new(AtomicBool::new(false));
        let (tx, rx) = sync_channel(QUEUE_BATCHES);
        let (closed_tx, closed) = channel();
        let mut side = WriterThread {
            writer,
            path: path.clone(),
            error: None,
            failed: failed.clone(),
            closed: closed_tx,
        };
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || {
                side.run(&rx);
                side.finish()
            })
            .map_err(|e| LogError::Write { path: path.clone(), source: mcap::McapError::Io(e) })?;
        Ok(Self {
            jobs: Some(tx),
            thread: Some(thread),
            batch: Vec::with_capacity(BATCH_BYTES + 4096),
            failed,
            path,
            closed: Mutex::new(closed),
            close_pending: false,
        })
    }

    /// Whether the run's log has failed (messages are then skipped).
    pub(crate) fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }

    fn send(&mut self, job: Job) {
        let sent = self.jobs.as_ref().is_some_and(|tx| tx.send(job).is_ok());
        if !sent {
            // The writer thread is gone (it panicked): finish reports it.
            self.failed.store(true, Ordering::Relaxed);
        }
    }

    fn flush_batch(&mut self) {
        if !self.batch.is_empty() {
            let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_BYTES + 4096));
            self.send(Job::Messages(batch));
        }
    }

    /// Registers schema `id` (sent after the messages before it).
    pub(crate) fn add_schema(&mut self, id: u16, name: &str, encoding: &'static str, data: Vec<u8>) {
        self.flush_batch();
        self.send(Job::Schema { id, name: name.to_owned(), encoding, data });
    }

    /// Registers channel `id` of schema `schema_id` on `topic`.
    pub(crate) fn add_channel(&mut self, id: u16, schema_id: u16, topic: &str, encoding: &'static str) {
        self.flush_batch();
        self.send(Job::Channel { id, schema_id, topic: topic.to_owned(), encoding });
    }

    /// Appends a message whose payload `encode` writes into the batch; `Err` from `encode`
    /// fails the log (as the first error if none came before).
    pub(crate) fn write_message(
        &mut self,
        header: &MessageHeader,
        encode: impl FnOnce(&mut Vec<u8>) -> Result<(), LogError>,
    ) {
        let start = self.batch.len();
        self.batch.extend_from_slice(&header.channel_id.to_le_bytes());
        self.batch.extend_from_slice(&header.sequence.to_le_bytes());
        self.batch.extend_from_slice(&header.log_time.to_le_bytes());
        self.batch.extend_from_slice(&header.publish_time.to_le_bytes());
        self.batch.extend_from_slice(&[0; 4]);
        if let Err(e) = encode(&mut self.batch) {
            self.batch.truncate(start);
            self.flush_batch();
            self.send(Job::Fail(e));
            return;
        }
        let len = (self.batch.len() - start - HEADER_BYTES) as u32;
        self.batch[start + HEADER_BYTES - 4..start + HEADER_BYTES].copy_from_slice(&len.to_le_bytes());
        if self.batch.len() >= BATCH_BYTES {
            self.flush_batch();
        }
    }

    /// Ends the current chunk after the messages queued so far and has the file flushed (the
    /// chunk is then readable after a SIGKILL); first waits until the previous close is done,
    /// so that the writer thread is at most one close behind.
    pub(crate) fn close_chunk(&mut self) {
        if self.close_pending {
            // Err: the writer thread is gone (it panicked); `send` below marks the log failed.
            let _ = self.closed.get_mut().unwrap_or_else(PoisonError::into_inner).recv();
        }
        self.flush_batch();
        self.send(Job::CloseChunk);
        self.close_pending = true;
    }

    /// Writes what is queued, the summary and the index, flushes the file and returns the first
    /// error of the run. Waits for the writer thread.
    pub(crate) fn finish(&mut self) -> Result<(), LogError> {
        self.flush_batch();
        drop(self.jobs.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) | None => Err(LogError::Write {
                path: self.path.clone(),
                source: mcap::McapError::Io(std::io::Error::other("the log writer thread panicked")),
            }),
        }
    }
}
