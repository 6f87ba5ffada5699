//! `orchestrator watch RUN_NAME`: the live view of a running multi-process run.
//!
//! A read-only iceoryx2 subscriber to the run's view services (`swarm/view`, the frames the
//! orchestrator publishes after each merged step and on each supervision tick, and
//! `swarm/view/fields`, the whole map's fields at most every 250 ms while a watcher is
//! connected; see `crate::runtime::view`), and an HTTP server on 127.0.0.1 (axum on tokio)
//! that serves the replay page in live mode at `/` and streams the run as server-sent events
//! at `/events` (`?fields=N`: at most N field frames a second, 0 to 4, default 1).
//!
//! The watcher never slows the run: its subscriber's buffer overflows onto its own oldest
//! frames (the publisher never waits), and it wakes on the view event at most every
//! [`COALESCE`]. A browser that joins late first gets every step frame received so far.
//! The server exits once the run's last step is in (or the orchestrator is gone).

use crate::analysis::folder::{self, LoggedEvent};
use crate::analysis::view::{self as page, base64, event_row};
use axum::extract::{RawQuery, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::StreamExt;
use msgs::ipc::{self, Bus};
use msgs::view::{AgentState, Health, ViewBody, ViewFields, ViewFrame, ViewStep};
use msgs::{service, Event, Role};
use serde_json::json;
use std::convert::Infallible;
use std::future::IntoFuture;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::broadcast;

/// The least time between two wake-ups of the watcher's subscriber loop.
pub const COALESCE: Duration = Duration::from_millis(20);
/// The least time between two health messages to the browsers.
const HEALTH_EVERY: Duration = Duration::from_millis(200);

#[derive(Debug, Clone)]
pub struct WatchOptions {
    pub run_name: String,
    /// 0: any free port.
    pub port: u16,
    /// How long to wait for the run's first frame.
    pub wait: Duration,
}

#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error("--run-name `{0}`: may only hold letters, digits, '_' and '-'")]
    BadName(String),
    #[error("no frame from run `{run}` within {waited:?}: is it running (multi-process) under that name?")]
    NoRun { run: String, waited: Duration },
    #[error("cannot listen on 127.0.0.1:{port}: {source}")]
    Bind { port: u16, source: std::io::Error },
    #[error("iceoryx2: {0}")]
    Ipc(#[from] msgs::ipc::IpcError),
    #[error("the run folder {}: {source}", dir.display())]
    Folder { dir: PathBuf, source: page::ViewError },
    #[error("{0}")]
    Other(String),
}

/// One message to the browsers.
#[derive(Debug, Clone)]
enum Msg {
    Step(Arc<str>),
    Health(Arc<str>),
    Fields(Arc<str>),
    End,
}

/// What the subscriber thread shares with the server.
struct Shared {
    /// Every step frame received so far (JSON), for browsers that join late.
    history: Vec<Arc<str>>,
    /// The newest health and fields (JSON).
    health: Option<Arc<str>>,
    fields: Option<Arc<str>>,
    /// Every fault seen so far: `[step, event, agent]`.
    faults: Vec<serde_json::Value>,
    ended: bool,
    /// Dropped when the run ends, which ends every browser's stream.
    tx: Option<broadcast::Sender<Msg>>,
}

impl Shared {
    fn send(&self, m: Msg) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(m);
        }
    }

    fn subscribe(&self) -> broadcast::Receiver<Msg> {
        match &self.tx {
            Some(tx) => tx.subscribe(),
            None => broadcast::channel(1).1, // its sender is gone: ends at once
        }
    }
}

type SharedRef = Arc<Mutex<Shared>>;

fn role_name(r: Role) -> String {
    match r {
        Role::Place(t) => format!("place {t}"),
        Role::Uav(k) => format!("uav {k}"),
        Role::Gateway(h) => format!("gateway {h}"),
    }
}

/// A step frame as the page reads it (see `view.js`, "live").
pub fn step_json(s: &ViewStep) -> String {
    let moves: Vec<serde_json::Value> = s
        .moves
        .iter()
        .map(|m| {
            let (x, y) = m.nav.map_or((m.to.x as f64, m.to.y as f64), |n| (n.pos.x, n.pos.y));
            json!([m.uav, x, y, m.heading.index(), m.mode.name()])
        })
        .collect();
    let t = s.step;
    let events: Vec<[i64; 5]> = s
        .events
        .iter()
        .map(|e| {
            event_row(&match *e {
                Event::ObstacleMarked { uav, cell } => LoggedEvent::ObstacleMarked { step: t, x: cell.x, y: cell.y, uav: uav as u32 },
                Event::TargetFound { target, uav } => LoggedEvent::Found { step: t, target: target as u32, uav: uav as u32 },
                Event::TargetRevisited { target, uav, response } => {
                    LoggedEvent::Revisited { step: t, target: target as u32, uav: uav as u32, response }
                }
                Event::RevisitSignal { target } => LoggedEvent::Signal { step: t, target: target as u32 },
                Event::LeaderArrived { uav } => LoggedEvent::LeaderArrived { step: t, uav: uav as u32 },
            })
        })
        .collect();
    json!({"step": t, "moves": moves, "events": events, "found": s.found, "coverage": s.coverage}).to_string()
}

/// The page's `network` (tiles and hosts) from the agents a health message lists, for a map
/// of `width` x `height` (`analysis::view::network_of`).
fn network_json(h: &Health, width: i32, height: i32) -> serde_json::Value {
    let spec = page::cut_of(h.agents.iter().filter_map(|a| if let Role::Place(t) = a.role { Some((t.tx, t.ty)) } else { None }));
    let hosts = h.agents.iter().map(|a| a.host).max().map_or(1, |m| m + 1);
    page::network_of(width, height, spec, hosts, true)
}

fn health_json(h: &Health, steps: u32, faults: &[serde_json::Value], network: &serde_json::Value) -> String {
    // [name, state, restarts, pid, host, wake-ups/s, messages/s, RSS KiB] (view.js, "network")
    let agents: Vec<serde_json::Value> = h
        .agents
        .iter()
        .map(|a| json!([role_name(a.role), a.state.name(), a.restarts, a.pid, a.host, a.wakeups_per_s, a.messages_per_s, a.rss_kib]))
        .collect();
    let restarts: u32 = h.agents.iter().map(|a| a.restarts).sum();
    json!({"step": h.step, "steps": steps, "steps_per_s": h.steps_per_s, "restarts": restarts, "agents": agents, "faults": faults,
           "network": network})
    .to_string()
}

fn fields_json(f: &ViewFields, l: folder::Lambdas) -> String {
    let b = |v: &[f32]| base64(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
    let sum: Vec<f32> =
        (0..f.target.len()).map(|i| (l.ta * f.target[i] as f64 + l.th * f.obstacle[i] as f64 + l.tr * f.path[i] as f64) as f32).collect();
    json!({"step": f.step, "target": b(&f.target), "obstacle": b(&f.obstacle), "path": b(&f.path), "sum": b(&sum),
           "nav": if f.nav.is_empty() { None } else { Some(b(&f.nav)) }})
    .to_string()
}

/// The watcher's side of a run. Its fields drop in order, so the membership goes last, once
/// the node is gone: the last process out of the run removes its files, this watcher too.
struct ViewPorts {
    frames: ipc::Subscriber<ViewFrame>,
    fields: ipc::Subscriber<ViewFields>,
    waiter: ipc::Waiter,
    bus: Bus,
    _member: ipc::Member,
}

impl ViewPorts {
    fn open(run_name: &str) -> Result<ViewPorts, WatchError> {
        let member = ipc::Member::join(run_name)?;
        let bus = Bus::new(run_name, "watcher")?;
        let frames = bus.view_subscriber(&service::view_frames_any())?;
        let fields = bus.view_subscriber(&service::view_fields_any())?;
        let waiter = ipc::Waiter::new(vec![bus.view_listener()?], Duration::from_millis(500))
            .map_err(|e| WatchError::Other(format!("waitset: {e}")))?;
        Ok(ViewPorts { frames, fields, waiter, bus, _member: member })
    }
}

/// The subscriber loop (its own thread: iceoryx2 ports stay on it). Sends the first frame's
/// run folder and step count through `first`, then keeps `shared` up to date until the run ends.
fn subscribe(
    run_name: String,
    first: std::sync::mpsc::Sender<Result<(PathBuf, u32), WatchError>>,
    shared: SharedRef,
    quit: Arc<std::sync::atomic::AtomicBool>,
) {
    let fail = |e: WatchError| {
        let _ = first.send(Err(e));
    };
    let mut view = match ViewPorts::open(&run_name) {
        Ok(v) => v,
        Err(e) => return fail(e),
    };
    let ViewPorts { frames, fields: fields_sub, bus, waiter, .. } = &mut view;
    let mut first = Some(first);
    let mut lambdas: Option<folder::Lambdas> = None;
    let mut map_size = (0, 0);
    let mut network = serde_json::Value::Null;
    let mut orchestrator: Option<u32> = None;
    let mut steps = 0u32;
    let mut last_step = 0u32;
    let mut last_states: Vec<(Role, AgentState)> = Vec::new();
    let mut last_health = Instant::now() - HEALTH_EVERY;
    let mut pending_faults: Vec<serde_json::Value> = Vec::new();
    let mut newest_health: Option<Health> = None;
    let _ = waiter.run(|_, _| -> Result<ipc::Flow, ipc::IpcError> {
        if quit.load(std::sync::atomic::Ordering::Relaxed) {
            return Ok(ipc::Flow::Stop);
        }
        // frames that arrive together are sent together: at most one batch per COALESCE
        std::thread::sleep(COALESCE);
        let mut got: Vec<Result<ViewFrame, _>> = Vec::new();
        if frames.drain(bus.run, &mut got).is_err() {
            return Ok(ipc::Flow::Stop);
        }
        let mut end = false;
        for f in got.into_iter().flatten() {
            orchestrator = Some(f.orchestrator_pid);
            steps = f.steps;
            if let Some(tx) = first.take() {
                let dir = PathBuf::from(&f.run_dir);
                lambdas = folder::read_lambdas(&dir).ok();
                map_size = folder::read_world(&dir).map_or((0, 0), |w| (w.width, w.height));
                let _ = tx.send(Ok((dir, f.steps)));
            }
            let health = match f.body {
                ViewBody::Step(s) => {
                    if s.step <= last_step {
                        continue; // a frame of a redone step (after a roll-back): shown once
                    }
                    last_step = s.step;
                    let j: Arc<str> = step_json(&s).into();
                    let mut sh = shared.lock().expect("shared");
                    sh.history.push(j.clone());
                    sh.send(Msg::Step(j));
                    end |= s.step >= f.steps;
                    s.health
                }
                ViewBody::Health(h) => h,
            };
            // Faults: what changed in the agents' states since the last frame.
            for a in &health.agents {
                let before = last_states.iter().find(|(r, _)| *r == a.role).map(|x| x.1).unwrap_or(AgentState::Alive);
                let ev = match (before, a.state) {
                    (AgentState::Alive, AgentState::Restarting) => Some("agent_died"),
                    (AgentState::Restarting, AgentState::Alive) => Some("agent_restarted"),
                    (b, AgentState::Lost) if b != AgentState::Lost => Some("agent_lost"),
                    _ => None,
                };
                if let Some(ev) = ev {
                    pending_faults.push(json!([health.step + 1, ev, role_name(a.role)]));
                }
            }
            last_states = health.agents.iter().map(|a| (a.role, a.state)).collect();
            newest_health = Some(health);
        }
        if let Some(h) = &newest_health {
            if network.is_null() {
                network = network_json(h, map_size.0, map_size.1);
            }
            if last_health.elapsed() >= HEALTH_EVERY || !pending_faults.is_empty() || end {
                let mut sh = shared.lock().expect("shared");
                sh.faults.extend(pending_faults.iter().cloned());
                let j: Arc<str> = health_json(h, steps, &pending_faults, &network).into();
                sh.health = Some(health_json(h, steps, &sh.faults, &network).into());
                sh.send(Msg::Health(j));
                pending_faults.clear();
                last_health = Instant::now();
            }
        }
        let mut fl: Vec<Result<ViewFields, _>> = Vec::new();
        let _ = fields_sub.drain(bus.run, &mut fl);
        if let (Some(f), Some(l)) = (fl.into_iter().flatten().last(), lambdas) {
            let j: Arc<str> = fields_json(&f, l).into();
            let mut sh = shared.lock().expect("shared");
            sh.fields = Some(j.clone());
            sh.send(Msg::Fields(j));
        }
        let gone = orchestrator.is_some_and(|p| !ipc::process_alive(p));
        if end || gone {
            return Ok(ipc::Flow::Stop);
        }
        Ok(ipc::Flow::Continue)
    });
    if let Some(tx) = first.take() {
        let _ = tx.send(Err(WatchError::Other(format!("run `{run_name}` ended before its first frame"))));
    }
    let mut sh = shared.lock().expect("shared");
    sh.ended = true;
    sh.send(Msg::End);
    sh.tx = None;
}

struct App {
    page: String,
    shared: SharedRef,
}

fn text(status: StatusCode, msg: String) -> Response {
    (status, [(header::CONTENT_TYPE, "text/plain; charset=utf-8")], msg + "\n").into_response()
}

async fn index(State(app): State<Arc<App>>) -> Response {
    ([(header::CONTENT_TYPE, "text/html; charset=utf-8"), (header::CACHE_CONTROL, "no-store")], app.page.clone()).into_response()
}

/// `?fields=N`: field frames per second for this browser.
fn parse_query(q: Option<&str>) -> Result<f64, String> {
    let mut rate = 1.0;
    for kv in q.unwrap_or("").split('&').filter(|s| !s.is_empty()) {
        let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
        match k {
            "fields" => match v.parse::<u32>() {
                Ok(n) if n <= 4 => rate = n as f64,
                _ => return Err(format!("fields={v}: expected a whole number of field frames per second from 0 to 4")),
            },
            other => return Err(format!("unknown query parameter `{other}`: /events takes fields=N (0 to 4)")),
        }
    }
    Ok(rate)
}

async fn events(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    let rate = match parse_query(q.as_deref()) {
        Ok(r) => r,
        Err(e) => return text(StatusCode::BAD_REQUEST, e),
    };
    let (mut first, rx) = {
        let sh = app.shared.lock().expect("shared");
        let mut v: Vec<Msg> = sh.history.iter().cloned().map(Msg::Step).collect();
        v.extend(sh.health.clone().map(Msg::Health));
        if rate > 0.0 {
            v.extend(sh.fields.clone().map(Msg::Fields));
        }
        if sh.ended {
            v.push(Msg::End);
        }
        (v, sh.subscribe())
    };
    // A browser that lags behind loses messages (never the watcher's time).
    let live = tokio_stream::wrappers::BroadcastStream::new(rx).filter_map(|m| std::future::ready(m.ok()));
    let all = futures_util::stream::iter(std::mem::take(&mut first)).chain(live);
    let every = if rate > 0.0 { Duration::from_secs_f64(1.0 / rate) } else { Duration::MAX };
    let stream = all
        .scan((false, None::<Instant>), move |(done, last_fields), m| {
            let out = if *done {
                None
            } else {
                Some(match m {
                    Msg::Step(j) => Some(SseEvent::default().event("step").data(&*j)),
                    Msg::Health(j) => Some(SseEvent::default().event("health").data(&*j)),
                    Msg::Fields(j) if rate > 0.0 && last_fields.is_none_or(|t: Instant| t.elapsed() >= every) => {
                        *last_fields = Some(Instant::now());
                        Some(SseEvent::default().event("fields").data(&*j))
                    }
                    Msg::Fields(_) => None,
                    Msg::End => {
                        *done = true;
                        Some(SseEvent::default().event("end").data("the run has ended"))
                    }
                })
            };
            std::future::ready(out)
        })
        .filter_map(|e| std::future::ready(e.map(Ok::<_, Infallible>)));
    Sse::new(stream).keep_alive(KeepAlive::default()).into_response()
}

async fn not_found(uri: axum::http::Uri) -> Response {
    text(StatusCode::NOT_FOUND, format!("no such page: {} (the watcher serves / and /events)", uri.path()))
}

async fn not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> Response {
    text(StatusCode::METHOD_NOT_ALLOWED, format!("{method} {}: the watcher only answers GET", uri.path()))
}

/// Whether a `Host` header names this machine's loopback: `127.0.0.1`, `localhost` or
/// `[::1]`, with or without a port.
fn loopback_host(host: &str) -> bool {
    let (name, port) = match host.strip_prefix('[') {
        Some(rest) => match rest.split_once(']') {
            Some((name, port)) => (name, port),
            None => return false,
        },
        None => match host.split_once(':') {
            Some((name, _)) => (name, &host[name.len()..]),
            None => (host, ""),
        },
    };
    let port_ok = port.is_empty() || port.strip_prefix(':').is_some_and(|p| p.parse::<u16>().is_ok());
    port_ok && (name == "127.0.0.1" || name.eq_ignore_ascii_case("localhost") || name == "::1")
}

/// DNS rebinding: a page of another site whose name resolves to 127.0.0.1 could otherwise
/// read the live view from the user's browser. A request whose `Host` names anything but the
/// loopback gets a 403 (a request without one comes from no browser and is answered).
async fn only_loopback_hosts(req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    match req.headers().get(header::HOST).map(|h| h.to_str().unwrap_or("")) {
        Some(h) if !loopback_host(h) => {
            text(StatusCode::FORBIDDEN, format!("host `{h}` is not served: the live view answers 127.0.0.1, localhost and [::1] only"))
        }
        _ => next.run(req).await,
    }
}

/// Watch run `o.run_name` until it ends. Prints `watching RUN at http://127.0.0.1:PORT/` on
/// stdout once the page is served.
pub fn watch(o: &WatchOptions) -> Result<(), WatchError> {
    if o.run_name.is_empty() || !o.run_name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(WatchError::BadName(o.run_name.clone()));
    }
    let (tx, _) = broadcast::channel(4096);
    let shared: SharedRef =
        Arc::new(Mutex::new(Shared { history: Vec::new(), health: None, fields: None, faults: Vec::new(), ended: false, tx: Some(tx) }));
    let (first_tx, first_rx) = std::sync::mpsc::channel();
    let quit = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sub = {
        let (name, shared, quit) = (o.run_name.clone(), shared.clone(), quit.clone());
        std::thread::Builder::new()
            .name("view-subscriber".into())
            .spawn(move || subscribe(name, first_tx, shared, quit))
            .map_err(|e| WatchError::Other(e.to_string()))?
    };
    let result = match first_rx.recv_timeout(o.wait) {
        Ok(Ok((dir, _steps))) => serve(o, &dir, &shared),
        Ok(Err(e)) => Err(e),
        Err(_) => Err(WatchError::NoRun { run: o.run_name.clone(), waited: o.wait }),
    };
    // Whatever happened: the subscriber's node goes (it notices within a tick), and as the
    // run's last member out it takes the run's files with it (ipc::Member).
    quit.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = sub.join();
    result
}

/// Serve the live page of the run writing `dir` until the run ends.
fn serve(o: &WatchOptions, dir: &std::path::Path, shared: &SharedRef) -> Result<(), WatchError> {
    let mut data = page::world_data(dir).map_err(|e| WatchError::Folder { dir: dir.to_path_buf(), source: e })?;
    data["live"] = json!(true);
    // the tiles: agents.json is written before the first step (and so before the first frame)
    let network = folder::read_world(dir).map(|w| page::network(dir, &w)).unwrap_or_else(|_| page::network_of(0, 0, None, 1, true));
    let html = page::page(&data, &json!({"faults": [], "network": network}), &page::frames_data(None));
    let app = Arc::new(App { page: html, shared: shared.clone() });
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| WatchError::Other(e.to_string()))?;
    rt.block_on(async {
        let listener =
            tokio::net::TcpListener::bind(("127.0.0.1", o.port)).await.map_err(|e| WatchError::Bind { port: o.port, source: e })?;
        let port = listener.local_addr().map_err(|e| WatchError::Bind { port: o.port, source: e })?.port();
        println!("watching {} at http://127.0.0.1:{port}/", o.run_name);
        use std::io::Write;
        let _ = std::io::stdout().flush();
        let router = Router::new()
            .route("/", get(index))
            .route("/events", get(events))
            .fallback(not_found)
            .method_not_allowed_fallback(not_allowed)
            .layer(axum::middleware::from_fn(only_loopback_hosts))
            .with_state(app);
        let mut ended = shared.lock().expect("shared").subscribe();
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let serve = tokio::spawn(
            axum::serve(listener, router)
                .with_graceful_shutdown(async {
                    let _ = stop_rx.await;
                })
                .into_future(),
        );
        loop {
            match ended.recv().await {
                Ok(Msg::End) | Err(broadcast::error::RecvError::Closed) => break,
                _ => {}
            }
        }
        // Let the browsers read the end, then stop; a browser that holds on does not keep us.
        tokio::time::sleep(Duration::from_millis(300)).await;
        let _ = stop_tx.send(());
        let _ = tokio::time::timeout(Duration::from_secs(3), serve).await;
        Ok::<_, WatchError>(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_host_names_are_served() {
        for ok in ["127.0.0.1", "127.0.0.1:8080", "localhost", "LOCALHOST:1", "[::1]", "[::1]:80"] {
            assert!(loopback_host(ok), "{ok}");
        }
        for bad in
            ["", "evil.example", "127.0.0.1.evil.example", "localhost.evil:80", "[::1", "[::2]:80", "127.0.0.1:x", "127.0.0.1:99999", "::1"]
        {
            assert!(!loopback_host(bad), "{bad}");
        }
    }

    #[test]
    fn queries_are_checked() {
        assert_eq!(parse_query(None), Ok(1.0));
        assert_eq!(parse_query(Some("fields=3")), Ok(3.0));
        assert!(parse_query(Some("fields=abc")).unwrap_err().contains("fields=abc"));
        assert!(parse_query(Some("fields=9")).unwrap_err().contains("0 to 4"));
        assert!(parse_query(Some("step=3")).unwrap_err().contains("`step`"));
    }
}
