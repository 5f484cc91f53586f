//! Typed channels: the one way services talk (docs/rules.md, "IPC"). A channel is a
//! publish-subscribe service plus an event service of the same name; a [`Sender`] writes the
//! payload into shared memory and notifies, a [`Receiver`]'s listener wakes the owner's WaitSet and
//! [`Receiver::drain`] hands every waiting sample over. Slice channels carry a fixed header and a
//! `[u8]` body (XML, pictures).
//!
//! Only the launcher (and tests standing in for it) create services, with [`create`] /
//! [`create_slice`]; processes open them.

use std::fmt::Debug;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use ipc_types::wire::Checked;

/// The iceoryx2 service flavour every ActionPool process uses: separate processes, one thread
/// touching each port.
pub type Ipc = ipc::Service;

/// A failed channel operation, with the service's name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelError {
    pub service: String,
    pub message: String,
}

impl std::fmt::Display for ChannelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "service `{}`: {}", self.service, self.message)
    }
}

impl std::error::Error for ChannelError {}

fn err(service: &str, e: impl Debug) -> ChannelError {
    ChannelError {
        service: service.to_string(),
        message: format!("{e:?}"),
    }
}

fn service_name(name: &str) -> Result<ServiceName, ChannelError> {
    ServiceName::new(name).map_err(|e| err(name, e))
}

/// How often `wait_until` looks for samples that came without a wake-up (history).
const HISTORY_RECHECK: std::time::Duration = std::time::Duration::from_millis(200);

/// How a channel is sized when it is created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelOptions {
    pub max_publishers: usize,
    pub max_subscribers: usize,
    /// Samples each subscriber can hold before the oldest is overwritten (safe overflow).
    pub buffer: usize,
    /// Samples a late subscriber receives on connecting (for state topics).
    pub history: usize,
    /// Largest slice, in elements, for slice channels.
    pub max_slice_len: usize,
}

impl ChannelOptions {
    /// Commands and replies: several senders, nothing dropped under normal load.
    pub const COMMANDS: ChannelOptions = ChannelOptions {
        max_publishers: 8,
        // The replies of a pool have the most listeners: apctl, both executors, the
        // event-listener, an onlooker (a chaos run, a recorder) and room to spare.
        max_subscribers: 8,
        buffer: 32,
        history: 0,
        max_slice_len: 0,
    };
    /// States and statuses: the latest matters; a late subscriber gets it. Three publishers: the
    /// owner, its successor while a dead owner is not yet cleaned up, and a bridge to other
    /// hosts (iceoryx2's link holds a publisher on every service it carries).
    pub const STATE: ChannelOptions = ChannelOptions {
        max_publishers: 3,
        max_subscribers: 8,
        buffer: 4,
        history: 1,
        max_slice_len: 0,
    };
}

/// Services created by this process; they exist while it holds them (iceoryx2 removes a service
/// when its last owner goes), so the creator keeps this for as long as the graph runs.
#[derive(Default)]
pub struct Created(Vec<Box<dyn std::any::Any>>);

impl std::fmt::Debug for Created {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Created({} services)", self.0.len())
    }
}

impl Created {
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Creates the publish-subscribe and event services of a fixed-size channel.
pub fn create<T: ZeroCopySend + Debug + 'static>(
    node: &Node<Ipc>,
    name: &str,
    o: ChannelOptions,
    keep: &mut Created,
) -> Result<(), ChannelError> {
    let sn = service_name(name)?;
    let ps = node
        .service_builder(&sn)
        .publish_subscribe::<T>()
        .max_publishers(o.max_publishers)
        .max_subscribers(o.max_subscribers)
        .subscriber_max_buffer_size(o.buffer.max(1))
        .history_size(o.history)
        .enable_safe_overflow(true)
        .create()
        .map_err(|e| err(name, e))?;
    keep.0.push(Box::new(ps));
    create_event(node, name, o, keep)
}

/// Creates the publish-subscribe and event services of a header + `[E]` channel.
pub fn create_slice<H: ZeroCopySend + Debug + 'static, E: ZeroCopySend + Debug + 'static>(
    node: &Node<Ipc>,
    name: &str,
    o: ChannelOptions,
    keep: &mut Created,
) -> Result<(), ChannelError> {
    let sn = service_name(name)?;
    let ps = node
        .service_builder(&sn)
        .publish_subscribe::<[E]>()
        .user_header::<H>()
        .max_publishers(o.max_publishers)
        .max_subscribers(o.max_subscribers)
        .subscriber_max_buffer_size(o.buffer.max(1))
        .history_size(o.history)
        .enable_safe_overflow(true)
        .create()
        .map_err(|e| err(name, e))?;
    keep.0.push(Box::new(ps));
    create_event(node, name, o, keep)
}

fn create_event(
    node: &Node<Ipc>,
    name: &str,
    o: ChannelOptions,
    keep: &mut Created,
) -> Result<(), ChannelError> {
    let ev = node
        .service_builder(&service_name(name)?)
        .event()
        .max_notifiers(o.max_publishers.max(2))
        .max_listeners(o.max_subscribers.max(2))
        .create()
        .map_err(|e| err(name, e))?;
    keep.0.push(Box::new(ev));
    Ok(())
}

fn open_event(node: &Node<Ipc>, name: &str) -> Result<PortFactoryEvent, ChannelError> {
    node.service_builder(&service_name(name)?)
        .event()
        .open()
        .map_err(|e| err(name, e))
}

type PortFactoryEvent = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

/// A listener on the event service of channel `name` (a process that waits on a channel it does
/// not read itself: the bridge).
pub fn open_listener(node: &Node<Ipc>, name: &str) -> Result<Listener<Ipc>, ChannelError> {
    open_event(node, name)?
        .listener_builder()
        .create()
        .map_err(|e| err(name, e))
}

/// Drains with `look` until it finds what it waits for or `timeout` passes, sleeping on the
/// listener between looks (for tests and tools; services wait in a WaitSet).
fn wait_loop(
    listener: &Listener<Ipc>,
    name: &str,
    timeout: std::time::Duration,
    mut look: impl FnMut() -> Result<bool, ChannelError>,
) -> Result<bool, ChannelError> {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if look()? {
            return Ok(true);
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Ok(false);
        }
        // A late subscriber's history arrives without a notification: look again at least
        // every HISTORY_RECHECK.
        listener
            .timed_wait(|_| {}, left.min(HISTORY_RECHECK))
            .map_err(|e| err(name, e))?;
    }
}

/// Sends fixed-size payloads and wakes the receivers.
#[derive(Debug)]
pub struct Sender<T: ZeroCopySend + Debug + 'static> {
    name: String,
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
}

impl<T: ZeroCopySend + Debug + 'static> Sender<T> {
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<T>()
            .open()
            .map_err(|e| err(name, e))?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| err(name, e))?;
        let notifier = open_event(node, name)?
            .notifier_builder()
            .create()
            .map_err(|e| err(name, e))?;
        Ok(Self {
            name: name.to_string(),
            publisher,
            notifier,
        })
    }

    /// Connects subscribers that arrived since the last send, handing them the history (a state
    /// topic's latest sample). Senders of state call it periodically.
    pub fn refresh(&self) -> Result<(), ChannelError> {
        self.publisher
            .update_connections()
            .map_err(|e| err(&self.name, e))
    }

    /// Writes `value` into a loaned sample, sends it and notifies. Returns how many received it.
    // Inlined so a large payload is moved into shared memory once, not once per call layer.
    #[inline(always)]
    pub fn send(&self, value: T) -> Result<usize, ChannelError> {
        let n = self.publish(value)?;
        self.notifier.notify().map_err(|e| err(&self.name, e))?;
        Ok(n)
    }

    /// Sends without waking anyone: for receivers that poll (a real-time loop, a benchmark).
    #[inline(always)]
    pub fn publish(&self, value: T) -> Result<usize, ChannelError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(&self.name, e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| err(&self.name, e))
    }
}

/// Receives fixed-size payloads without being woken: what a process reads whenever it wakes for
/// something else (the clock, the robot's pose, the world model's latest snapshot). It has no
/// listener, so the sender's notification skips it: no system call on either side for it, where
/// a [`Receiver`] that is never waited on costs its reader two (`recvfrom`) at every look and its
/// sender one (`sendto`) after each.
#[derive(Debug)]
pub struct Polled<T: ZeroCopySend + Debug + 'static> {
    name: String,
    subscriber: Subscriber<Ipc, T, ()>,
    dropped: Dropped,
}

/// Counts the samples a receiver dropped because their bytes meant nothing, and says so in the
/// log: the first ten, then every thousandth (a hostile writer must not flood the log).
#[derive(Debug, Default)]
struct Dropped(std::cell::Cell<u64>);

impl Dropped {
    fn note(&self, channel: &str, e: &ipc_types::wire::Unknown) {
        let n = self.0.get() + 1;
        self.0.set(n);
        if n <= 10 || n.is_multiple_of(1000) {
            tracing::warn!("{channel}: a sample dropped ({n} so far): {e}");
        }
    }
}

impl<T: ZeroCopySend + Debug + Checked + 'static> Polled<T> {
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        Self::open_buffered(node, name, None)
    }

    /// A reader of a state topic that wants only the newest sample: its queue holds one, which
    /// each new sample replaces. A look after a long sleep then takes one sample instead of the
    /// channel's whole buffer.
    pub fn latest(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        Self::open_buffered(node, name, Some(1))
    }

    fn open_buffered(
        node: &Node<Ipc>,
        name: &str,
        buffer: Option<usize>,
    ) -> Result<Self, ChannelError> {
        let builder = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<T>()
            .open()
            .map_err(|e| err(name, e))?;
        let builder = builder.subscriber_builder();
        let builder = match buffer {
            Some(n) => builder.buffer_size(n),
            None => builder,
        };
        let subscriber = builder.create().map_err(|e| err(name, e))?;
        Ok(Self {
            name: name.to_string(),
            subscriber,
            dropped: Dropped::default(),
        })
    }

    /// Hands the oldest waiting sample, if any, to `f` in place.
    /// A sample whose bytes mean nothing ([`Checked`]) counts as received but is not handed on.
    pub fn try_receive(&self, f: impl FnOnce(&T)) -> Result<bool, ChannelError> {
        match self.subscriber.receive().map_err(|e| err(&self.name, e))? {
            Some(sample) => {
                match sample.payload().check() {
                    Ok(()) => f(sample.payload()),
                    Err(e) => self.dropped.note(&self.name, &e),
                }
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Hands every waiting sample to `f`, oldest first.
    pub fn drain(&self, mut f: impl FnMut(&T)) -> Result<usize, ChannelError> {
        let mut n = 0;
        while let Some(sample) = self.subscriber.receive().map_err(|e| err(&self.name, e))? {
            match sample.payload().check() {
                Ok(()) => {
                    f(sample.payload());
                    n += 1;
                }
                Err(e) => self.dropped.note(&self.name, &e),
            }
        }
        Ok(n)
    }
}

/// Receives fixed-size payloads; its listener goes into the owner's WaitSet.
#[derive(Debug)]
pub struct Receiver<T: ZeroCopySend + Debug + 'static> {
    rx: Polled<T>,
    listener: Listener<Ipc>,
}

impl<T: ZeroCopySend + Debug + Checked + 'static> Receiver<T> {
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        // The listener first: a sample that reaches the subscriber is then never one whose
        // notification went to nobody (apctl sends a launcher command once).
        let listener = open_listener(node, name)?;
        Ok(Self {
            rx: Polled::open(node, name)?,
            listener,
        })
    }

    /// What a WaitSet attaches to.
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// Waits up to `timeout` for a sample for which `f` returns true, handing every sample that
    /// arrives meanwhile to `f` (for tests and tools; services wait in a WaitSet).
    pub fn wait_until(
        &self,
        timeout: std::time::Duration,
        mut f: impl FnMut(&T) -> bool,
    ) -> Result<bool, ChannelError> {
        wait_loop(&self.listener, &self.rx.name, timeout, || {
            let mut found = false;
            self.drain(|v| found |= f(v))?;
            Ok(found)
        })
    }

    /// Hands the oldest waiting sample, if any, to `f` in place; no wake-ups are consumed (for
    /// receivers that poll).
    /// A sample whose bytes mean nothing ([`Checked`]) counts as received but is not handed on.
    pub fn try_receive(&self, f: impl FnOnce(&T)) -> Result<bool, ChannelError> {
        self.rx.try_receive(f)
    }

    /// Consumes the wake-ups and hands every waiting sample to `f`, oldest first.
    pub fn drain(&self, f: impl FnMut(&T)) -> Result<usize, ChannelError> {
        self.listener
            .try_wait(|_| {})
            .map_err(|e| err(&self.rx.name, e))?;
        self.rx.drain(f)
    }
}

/// Sends a header and a body of elements (bytes by default).
#[derive(Debug)]
pub struct SliceSender<
    H: ZeroCopySend + Debug + Default + 'static,
    E: ZeroCopySend + Debug + Copy + 'static = u8,
> {
    name: String,
    publisher: Publisher<Ipc, [E], H>,
    notifier: Notifier<Ipc>,
}

impl<H: ZeroCopySend + Debug + Default + 'static, E: ZeroCopySend + Debug + Copy + 'static>
    SliceSender<H, E>
{
    /// `initial_len`: the body size to reserve; larger bodies reallocate.
    pub fn open(node: &Node<Ipc>, name: &str, initial_len: usize) -> Result<Self, ChannelError> {
        let service = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<[E]>()
            .user_header::<H>()
            .open()
            .map_err(|e| err(name, e))?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(initial_len.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| err(name, e))?;
        let notifier = open_event(node, name)?
            .notifier_builder()
            .create()
            .map_err(|e| err(name, e))?;
        Ok(Self {
            name: name.to_string(),
            publisher,
            notifier,
        })
    }

    /// Like [`Sender::refresh`].
    pub fn refresh(&self) -> Result<(), ChannelError> {
        self.publisher
            .update_connections()
            .map_err(|e| err(&self.name, e))
    }

    pub fn send(&self, header: H, body: &[E]) -> Result<usize, ChannelError> {
        let n = self.publish(header, body)?;
        self.notifier.notify().map_err(|e| err(&self.name, e))?;
        Ok(n)
    }

    /// Sends without waking anyone (see [`Sender::publish`]).
    pub fn publish(&self, header: H, body: &[E]) -> Result<usize, ChannelError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(body.len())
            .map_err(|e| err(&self.name, e))?;
        *sample.user_header_mut() = header;
        sample
            .write_from_slice(body)
            .send()
            .map_err(|e| err(&self.name, e))
    }
}

/// Receives a header and a body of elements without being woken (see [`Polled`]).
#[derive(Debug)]
pub struct SlicePolled<H: ZeroCopySend + Debug + 'static, E: ZeroCopySend + Debug + 'static = u8> {
    name: String,
    subscriber: Subscriber<Ipc, [E], H>,
    dropped: Dropped,
}

/// A slice sample is believed when its header and every element are ([`Checked`]).
fn slice_check<H: Checked, E: Checked>(h: &H, body: &[E]) -> Result<(), ipc_types::wire::Unknown> {
    h.check()?;
    if E::TRIVIAL {
        return Ok(());
    }
    body.iter().try_for_each(Checked::check)
}

impl<H: ZeroCopySend + Debug + Checked + 'static, E: ZeroCopySend + Debug + Checked + 'static>
    SlicePolled<H, E>
{
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        Self::open_buffered(node, name, None)
    }

    /// Like [`Polled::latest`]: only the newest sample is kept (a snapshot is the whole model).
    pub fn latest(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        Self::open_buffered(node, name, Some(1))
    }

    fn open_buffered(
        node: &Node<Ipc>,
        name: &str,
        buffer: Option<usize>,
    ) -> Result<Self, ChannelError> {
        let builder = node
            .service_builder(&service_name(name)?)
            .publish_subscribe::<[E]>()
            .user_header::<H>()
            .open()
            .map_err(|e| err(name, e))?;
        let builder = builder.subscriber_builder();
        let builder = match buffer {
            Some(n) => builder.buffer_size(n),
            None => builder,
        };
        let subscriber = builder.create().map_err(|e| err(name, e))?;
        Ok(Self {
            name: name.to_string(),
            subscriber,
            dropped: Dropped::default(),
        })
    }

    /// Like [`Polled::try_receive`].
    pub fn try_receive(&self, f: impl FnOnce(&H, &[E])) -> Result<bool, ChannelError> {
        match self.subscriber.receive().map_err(|e| err(&self.name, e))? {
            Some(sample) => {
                match slice_check(sample.user_header(), sample.payload()) {
                    Ok(()) => f(sample.user_header(), sample.payload()),
                    Err(e) => self.dropped.note(&self.name, &e),
                }
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Hands every waiting sample to `f`, oldest first.
    pub fn drain(&self, mut f: impl FnMut(&H, &[E])) -> Result<usize, ChannelError> {
        let mut n = 0;
        while let Some(sample) = self.subscriber.receive().map_err(|e| err(&self.name, e))? {
            match slice_check(sample.user_header(), sample.payload()) {
                Ok(()) => {
                    f(sample.user_header(), sample.payload());
                    n += 1;
                }
                Err(e) => self.dropped.note(&self.name, &e),
            }
        }
        Ok(n)
    }
}

/// Receives a header and a body of elements (bytes by default).
#[derive(Debug)]
pub struct SliceReceiver<H: ZeroCopySend + Debug + 'static, E: ZeroCopySend + Debug + 'static = u8>
{
    rx: SlicePolled<H, E>,
    listener: Listener<Ipc>,
}

impl<H: ZeroCopySend + Debug + Checked + 'static, E: ZeroCopySend + Debug + Checked + 'static>
    SliceReceiver<H, E>
{
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ChannelError> {
        // The listener first (see [`Receiver::open`]).
        let listener = open_listener(node, name)?;
        Ok(Self {
            rx: SlicePolled::open(node, name)?,
            listener,
        })
    }

    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// Like [`Receiver::wait_until`].
    pub fn wait_until(
        &self,
        timeout: std::time::Duration,
        mut f: impl FnMut(&H, &[E]) -> bool,
    ) -> Result<bool, ChannelError> {
        wait_loop(&self.listener, &self.rx.name, timeout, || {
            let mut found = false;
            self.drain(|h, b| found |= f(h, b))?;
            Ok(found)
        })
    }

    /// Like [`Receiver::try_receive`].
    pub fn try_receive(&self, f: impl FnOnce(&H, &[E])) -> Result<bool, ChannelError> {
        self.rx.try_receive(f)
    }

    /// Like [`Receiver::drain`].
    pub fn drain(&self, f: impl FnMut(&H, &[E])) -> Result<usize, ChannelError> {
        self.listener
            .try_wait(|_| {})
            .map_err(|e| err(&self.rx.name, e))?;
        self.rx.drain(f)
    }
}

/// Creates every service of one robot with these Resources (what the launcher does before it
/// spawns anything).
pub fn create_robot(
    node: &Node<Ipc>,
    n: &ipc_types::services::ServiceNames,
    resources: &[ipc_types::Resource],
) -> Result<Created, ChannelError> {
    let mut keep = Created::default();
    use ipc_types::{
        arm::*, base::*, el::*, executor::*, launch::*, pool::*, ptu::*, sim::*, world::*,
    };
    // Each Resource past the thesis's two brings a pool, an executor and a HAL that read the
    // robot's channels (the base's state, the world model's snapshot, the pools' statuses).
    let more = 3 * resources.len().saturating_sub(2);
    let widen = |o: ChannelOptions| ChannelOptions {
        max_subscribers: o.max_subscribers + more,
        ..o
    };
    let (c, s) = (
        widen(ChannelOptions::COMMANDS),
        widen(ChannelOptions::STATE),
    );
    // Every process follows the clock, and onlookers (a recorder, a monitor) with them.
    let clock = ChannelOptions {
        max_subscribers: 24,
        ..s
    };
    create::<SimClock>(node, &n.clock(), clock, &mut keep)?;
    create::<LaserScan>(node, &n.laser(), s, &mut keep)?;
    create::<BodyState>(node, &n.body(), s, &mut keep)?;
    create::<SimTruth>(node, &n.truth(), s, &mut keep)?;
    create::<DriveCommand>(node, &n.drive(), c, &mut keep)?;
    create::<PtuJointCommand>(node, &n.ptu_joint_command(), c, &mut keep)?;
    create::<PtuJointState>(node, &n.ptu_joint_state(), s, &mut keep)?;
    create::<ArmJointCommand>(node, &n.arm_joint_command(), c, &mut keep)?;
    create::<ArmJointState>(node, &n.arm_joint_state(), s, &mut keep)?;
    create::<ArmState>(node, &n.arm_state(), s, &mut keep)?;
    create::<ArmCommand>(node, &n.arm_command(), c, &mut keep)?;
    create_slice::<ImageHeader, u8>(node, &n.camera(), s, &mut keep)?;
    create::<BaseState>(node, &n.base_state(), s, &mut keep)?;
    create::<BaseCommand>(node, &n.base_command(), c, &mut keep)?;
    create::<PtuState>(node, &n.ptu_state(), s, &mut keep)?;
    create::<PtuCommand>(node, &n.ptu_command(), c, &mut keep)?;
    create_slice::<ImageHeader, u8>(node, &n.ptu_image(), c, &mut keep)?;
    create_slice::<ElCommandHeader, u8>(node, &n.el_command(), c, &mut keep)?;
    create::<ElEvent>(node, &n.el_event(), c, &mut keep)?;
    create_slice::<PoolListingHeader, u8>(node, &n.el_listing(), s, &mut keep)?;
    create::<WmObservation>(node, &n.wm_observation(), c, &mut keep)?;
    create::<WmCommand>(node, &n.wm_command(), c, &mut keep)?;
    create::<WmReply>(node, &n.wm_reply(), c, &mut keep)?;
    create::<WmChange>(node, &n.wm_change(), c, &mut keep)?;
    create_slice::<WmSnapshotHeader, WmObject>(node, &n.wm_snapshot(), s, &mut keep)?;
    create_slice::<TextureHeader, u8>(node, &n.wm_texture(), c, &mut keep)?;
    // A segment's pictures go back in one burst: room for all of them at once (Fig. 7.13 asks
    // a dozen; 48 is four times that), for the executors (any of them may stitch).
    let pictures = ChannelOptions {
        max_subscribers: resources.len().max(2),
        buffer: 48,
        ..c
    };
    create_slice::<TextureHeader, u8>(node, &n.wm_picture(), pictures, &mut keep)?;
    // Every process of the robot publishes its presence, and most listen to it (a kept sample
    // per publisher: a late subscriber learns every live peer's life).
    let presence = ChannelOptions {
        max_publishers: 32,
        max_subscribers: 32,
        buffer: 16,
        history: 1,
        max_slice_len: 0,
    };
    create::<ipc_types::Presence>(node, &n.presence(), presence, &mut keep)?;
    create::<Utterance>(node, &n.speech(), c, &mut keep)?;
    create::<LaunchCommand>(node, &n.launch_command(), c, &mut keep)?;
    create::<LaunchReply>(node, &n.launch_reply(), c, &mut keep)?;
    create_slice::<PoolListingHeader, u8>(node, &n.launch_status(), s, &mut keep)?;
    create::<ipc_types::bridge::BridgeStatus>(node, &n.bridge_status(), s, &mut keep)?;
    for &r in resources {
        create_slice::<CostRequestHeader, CostTarget>(node, &n.cost_request(r), c, &mut keep)?;
        create_slice::<CostReplyHeader, CostEstimate>(node, &n.cost_reply(r), c, &mut keep)?;
        create::<ElReply>(node, &n.el_reply(r), c, &mut keep)?;
        create::<PoolCommand>(node, &n.pool_command(r), c, &mut keep)?;
        create::<PoolReply>(node, &n.pool_reply(r), c, &mut keep)?;
        create::<PoolStatus>(node, &n.pool_status(r), s, &mut keep)?;
        create_slice::<PoolListingHeader, u8>(node, &n.pool_listing(r), s, &mut keep)?;
        create_slice::<RunHeader, u8>(node, &n.exec_run(r), c, &mut keep)?;
        create::<Control>(node, &n.exec_control(r), c, &mut keep)?;
        create::<Progress>(node, &n.exec_progress(r), c, &mut keep)?;
        create::<RunResult>(node, &n.exec_result(r), c, &mut keep)?;
        create::<ExecStatus>(node, &n.exec_status(r), s, &mut keep)?;
    }
    Ok(keep)
}
