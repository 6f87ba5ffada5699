//! The typed ports: publishers, subscribers, clients and servers of postcard messages (one
//! copy into shared memory per message: encoding straight into the sample needs a sizing
//! pass, which measured slower than the copy), and of the field payloads of
//! [`crate::layout`], whose sizes are arithmetic, written into the sample in place; and
//! waking a listener.

use super::{ClientId, Listener, Notifier, PublisherId, Svc};
use crate::ipc::{port_err, IpcError};
use crate::service::Raw;
use crate::{decode, WireError};
use serde::{de::DeserializeOwned, Serialize};

thread_local! {
    /// The encoding buffer of this thread's senders (see [`crate::encode_into`]).
    static ENCODED: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Call `f` with `body` encoded for run `run`, in this thread's reused buffer.
fn with_encoded<T: Serialize, R>(run: u64, body: &T, f: impl FnOnce(&[u8]) -> R) -> R {
    ENCODED.with(|b| {
        let mut b = b.borrow_mut();
        crate::encode_into(run, body, &mut b);
        f(&b)
    })
}
use std::marker::PhantomData;

type RawPub = iceoryx2::port::publisher::Publisher<Svc, [u8], ()>;
type RawSub = iceoryx2::port::subscriber::Subscriber<Svc, [u8], ()>;
type RawClient = iceoryx2::port::client::Client<Svc, [u8], (), [u8], ()>;
type RawServer = iceoryx2::port::server::Server<Svc, [u8], (), [u8], ()>;
type RawPending = iceoryx2::pending_response::PendingResponse<Svc, [u8], (), [u8], ()>;
type RawActive = iceoryx2::active_request::ActiveRequest<Svc, [u8], (), [u8], ()>;

/// A publisher of `T` (one copy into shared memory per message).
pub struct Publisher<T> {
    pub(super) port: RawPub,
    pub(super) name: String,
    /// This host's gateway, when the topic has subscribers on another host.
    pub(super) wake: Option<Notifier>,
    pub(super) _t: PhantomData<fn(&T)>,
}

impl<T> Publisher<T> {
    /// Loan a sample of `len` bytes, let `write` fill every byte of it, publish it; returns
    /// the receivers.
    fn send_in_place(&self, len: usize, write: impl FnOnce(&mut [std::mem::MaybeUninit<u8>])) -> Result<usize, IpcError> {
        let mut s = self.port.loan_slice_uninit(len).map_err(|e| port_err("loan", &self.name, e))?;
        write(s.payload_mut());
        // SAFETY: every writer passed here writes all `len` bytes (the layout writers assert
        // it).
        let n = unsafe { s.assume_init() }.send().map_err(|e| port_err("send", &self.name, e))?;
        if let Some(w) = &self.wake {
            notify(w);
        }
        Ok(n)
    }

    /// Publish `bytes` as they are (a gateway forwarding a sample); returns the receivers.
    pub fn send_bytes(&self, bytes: &[u8]) -> Result<usize, IpcError> {
        let s = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        let n = s.write_from_slice(bytes).send().map_err(|e| port_err("send", &self.name, e))?;
        if let Some(w) = &self.wake {
            notify(w);
        }
        Ok(n)
    }
}

impl<T: Serialize> Publisher<T> {
    /// Publish `body`; returns the number of receivers.
    pub fn send(&self, run: u64, body: &T) -> Result<usize, IpcError> {
        with_encoded(run, body, |bytes| self.send_bytes(bytes))
    }
}

impl<T> Publisher<T> {
    /// Deliver the history to subscribers that joined since the last send.
    pub fn update_connections(&self) {
        use iceoryx2::port::update_connections::UpdateConnections;
        let _ = self.port.update_connections();
    }
}

impl Publisher<crate::layout::ExchangeMsg> {
    /// Publish a neighbour exchange, written into the sample in the layout of
    /// [`crate::layout`]; returns the number of receivers.
    pub fn send_exchange(
        &self,
        stamp: crate::layout::Stamp,
        exchange: crate::Exchange,
        from: crate::TileId,
        moves: &[crate::Move],
        strips: &(impl crate::layout::StripSource + ?Sized),
    ) -> Result<usize, IpcError> {
        let len = crate::layout::exchange_len_from(crate::layout::moves_len(moves), strips);
        self.send_in_place(len, |out| crate::layout::write_exchange_from(out, stamp, exchange, from, moves, strips))
    }
}

/// A subscriber of `T`.
pub struct Subscriber<T> {
    pub(super) port: RawSub,
    pub(super) name: String,
    pub(super) _t: PhantomData<fn() -> T>,
}

impl<T> Subscriber<T> {
    /// Call `f` with the payload of every sample (for message types that borrow from it,
    /// decoded by the caller as `T` with their lifetime).
    pub fn for_each_sample(&self, mut f: impl FnMut(&[u8])) -> Result<(), IpcError> {
        self.for_each_sample_from(|_, bytes| f(bytes))
    }

    /// Call `f` with the payload of each sample while it returns `true`: the samples after
    /// the one it said `false` to stay queued (a receiver that has what it waits for saves
    /// the receive that would find the port empty).
    pub fn take_while(&self, mut f: impl FnMut(&[u8]) -> bool) -> Result<(), IpcError> {
        loop {
            match self.port.receive() {
                Ok(Some(sample)) if f(sample.payload()) => {}
                Ok(_) => return Ok(()),
                Err(e) => return Err(port_err("receive", &self.name, e)),
            }
        }
    }

    /// [`Subscriber::for_each_sample`], with the publisher each sample came from.
    pub fn for_each_sample_from(&self, mut f: impl FnMut(PublisherId, &[u8])) -> Result<(), IpcError> {
        loop {
            match self.port.receive() {
                Ok(Some(sample)) => f(sample.origin(), sample.payload()),
                Ok(None) => return Ok(()),
                Err(e) => return Err(port_err("receive", &self.name, e)),
            }
        }
    }
}

impl<T: DeserializeOwned> Subscriber<T> {
    /// Every sample waiting, decoded; failures are returned for counting, never applied.
    pub fn drain(&self, run: u64, out: &mut Vec<Result<T, WireError>>) -> Result<(), IpcError> {
        self.for_each_sample(|bytes| out.push(decode(run, bytes)))
    }
}

/// A client of requests `Req` answered by `Resp`.
pub struct Client<Req, Resp> {
    pub(super) port: RawClient,
    pub(super) name: std::sync::Arc<str>,
    pub(super) _t: PhantomData<fn(&Req) -> Resp>,
}

impl<Req: Serialize, Resp> Client<Req, Resp> {
    /// Send a request; drop the [`Reply`] for fire-and-forget.
    pub fn request(&self, run: u64, body: &Req) -> Result<Reply<Resp>, IpcError> {
        let pending = with_encoded(run, body, |bytes| {
            let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
            r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))
        })?;
        Ok(Reply { pending, name: self.name.clone(), _t: PhantomData })
    }
}

impl<Req, Resp> Client<Req, Resp> {
    /// Send `bytes` as they are (a gateway forwarding a request).
    pub fn request_bytes(&self, bytes: &[u8]) -> Result<Reply<Raw>, IpcError> {
        let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        let pending = r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))?;
        Ok(Reply { pending, name: self.name.clone(), _t: PhantomData })
    }

    /// Send `bytes` as they are, whatever they hold (for tests of what a server does with a
    /// malformed request); the reply is dropped.
    pub fn request_raw(&self, bytes: &[u8]) -> Result<(), IpcError> {
        let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        drop(r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))?);
        Ok(())
    }
}

/// The pending answer to one request.
pub struct Reply<Resp> {
    pending: RawPending,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn() -> Resp>,
}

impl<Resp> Reply<Resp> {
    /// Call `f` with each response that has arrived, as bytes; returns how many.
    pub fn receive_bytes(&self, mut f: impl FnMut(&[u8])) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(r) = self.pending.receive().map_err(|e| port_err("receive", &self.name, e))? {
            f(r.payload());
            n += 1;
        }
        Ok(n)
    }

    /// False once the server let the request go (answered or not) or is gone.
    pub fn is_connected(&self) -> bool {
        self.pending.is_connected()
    }
}

impl<Resp: DeserializeOwned> Reply<Resp> {
    /// The next response that has arrived, decoded (a failure is returned for counting).
    pub fn receive(&self, run: u64) -> Result<Option<Result<Resp, WireError>>, IpcError> {
        match self.pending.receive().map_err(|e| port_err("receive", &self.name, e))? {
            Some(r) => Ok(Some(decode(run, r.payload()))),
            None => Ok(None),
        }
    }
}

/// A server of requests `Req` answered by `Resp`.
pub struct Server<Req, Resp> {
    pub(super) port: RawServer,
    pub(super) name: std::sync::Arc<str>,
    pub(super) _t: PhantomData<fn(Req) -> Resp>,
}

impl<Req: DeserializeOwned, Resp> Server<Req, Resp> {
    /// The next request waiting, decoded (a failure is returned for counting), with the
    /// handle to answer it.
    pub fn receive(&self, run: u64) -> Result<Option<Incoming<Req, Resp>>, IpcError> {
        match self.port.receive().map_err(|e| port_err("receive", &self.name, e))? {
            Some(active) => {
                let req = decode(run, active.payload());
                Ok(Some((req, Request { active, name: self.name.clone(), _t: PhantomData })))
            }
            None => Ok(None),
        }
    }
}

impl<Req, Resp> Server<Req, Resp> {
    /// The next request waiting, undecoded (a gateway forwarding it).
    pub fn receive_raw(&self) -> Result<Option<Request<Resp>>, IpcError> {
        Ok(self.port.receive().map_err(|e| port_err("receive", &self.name, e))?.map(|active| Request {
            active,
            name: self.name.clone(),
            _t: PhantomData,
        }))
    }
}

/// A request as a server receives it: decoded (or why not), and the handle to answer it.
pub type Incoming<Req, Resp> = (Result<Req, WireError>, Request<Resp>);

/// A received request, to be answered (or dropped: a report is never answered).
pub struct Request<Resp> {
    active: RawActive,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn(&Resp)>,
}

impl<Resp: Serialize> Request<Resp> {
    pub fn respond(&self, run: u64, body: &Resp) -> Result<(), IpcError> {
        with_encoded(run, body, |bytes| self.respond_bytes(bytes))
    }
}

impl Request<crate::layout::WindowMsg> {
    /// Answer with window `w` of epoch `epoch`, written into the response sample in the
    /// layout of [`crate::layout`].
    pub fn respond_window(&self, run: u64, epoch: u32, w: &crate::Window) -> Result<(), IpcError> {
        self.respond_in_place(crate::layout::window_len_of(w), |out| crate::layout::write_window(out, run, epoch, w))
    }
}

impl<Resp> Request<Resp> {
    fn respond_in_place(&self, len: usize, write: impl FnOnce(&mut [std::mem::MaybeUninit<u8>])) -> Result<(), IpcError> {
        let mut r = self.active.loan_slice_uninit(len).map_err(|e| port_err("loan", &self.name, e))?;
        write(r.payload_mut());
        // SAFETY: every writer passed here writes all `len` bytes (they assert it).
        unsafe { r.assume_init() }.send().map_err(|e| port_err("respond", &self.name, e))
    }

    /// Answer with `bytes` as they are (a gateway forwarding a response).
    pub fn respond_bytes(&self, bytes: &[u8]) -> Result<(), IpcError> {
        let r = self.active.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        r.write_from_slice(bytes).send().map_err(|e| port_err("respond", &self.name, e))
    }

    /// The request's bytes.
    pub fn payload(&self) -> &[u8] {
        self.active.payload()
    }

    /// The client that sent it.
    pub fn origin(&self) -> ClientId {
        self.active.origin()
    }

    /// False once the client let the request go.
    pub fn is_connected(&self) -> bool {
        self.active.is_connected()
    }
}

/// Wake the listener behind `n`.
pub fn notify(n: &Notifier) {
    // A notify can only fail if the service is gone; the receiver's timeout covers that.
    let _ = n.notify();
}

/// Connect `n` to the listeners its service has now. iceoryx2 connects a notifier to the
/// listeners that exist when it is created, and to later ones at its next `notify`, which
/// then opens each one's trigger (some hundred allocations and an `open` a listener) on the
/// way to a wake-up; this does it ahead of time.
pub fn connect(n: &Notifier) {
    use iceoryx2::port::update_connections::UpdateConnections;
    // infallible for a notifier (iceoryx2 0.10)
    let _ = n.update_connections();
}

/// Drain a listener's pending events without blocking; how many notifications there were.
pub fn drain_events(l: &Listener) -> u64 {
    l.try_wait(|_| {}).unwrap_or(0)
}
