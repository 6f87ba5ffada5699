//! The wake-up ceiling: how many steps a second this machine can run with the swarm's
//! processes and the swarm's wake-ups per step, and nothing else: no model, no payloads.
//!
//! Every tile and every UAV is its own process, as in a run. A step does what a step of a
//! run does to the scheduler: each tile wakes its UAVs (a window), each UAV wakes its tile
//! back (a report), a tile whose UAVs have all reported raises its progress and wakes each
//! neighbour whose input is then complete (`msgs::progress::completes`), and a tile whose
//! neighbours have all published goes on to the next step. State lives on a progress board
//! (`msgs::board`); waking is iceoryx2 events through `ipc::Waiter`, as in the agents.
//!
//!   cargo run --release -p msgs --features ipc --example wake_ceiling -- 8x8 100 2000
//!   cargo run --release -p msgs --features ipc --example wake_ceiling -- 8x8 100 2000 ports
//!
//! prints the steps a second, the CPU a step and the context switches a step. A run of the
//! swarm cannot be faster than this on the same machine with the same tiles and UAVs.
//! With `ports` the step's data also goes over the run's own iceoryx2 services, at
//! swarm-200's sizes (`ports_agent`): what is left between that and a run is the agents'
//! own work.
use msgs::board::ProgressBoard;
use msgs::ipc::{self, Bus, Flow, Limits, RunBus, Waiter, Wake};
use msgs::progress::completes;
use msgs::{service, TileId, Tiling};
use std::time::{Duration, Instant};

struct Layout {
    tiling: Tiling,
    uavs: usize,
    steps: u64,
    /// `ports`: the data goes over the run's own iceoryx2 ports as well (see `ports_agent`).
    ports: bool,
}

impl Layout {
    fn tiles(&self) -> usize {
        self.tiling.count()
    }
    /// UAV `k`'s tile: spread evenly over the tiles, one or two each at 8x8 and 100 UAVs.
    fn home(&self, k: usize) -> TileId {
        let i = k * self.tiles() / self.uavs;
        TileId::new((i % self.tiling.nx()) as u16, (i / self.tiling.nx()) as u16)
    }
    // board slots: tiles' progress, then each UAV's served step, its reported step, then
    // every process's readiness
    fn progress(&self, t: TileId) -> usize {
        self.tiling.slot(t)
    }
    fn served(&self, k: usize) -> usize {
        self.tiles() + k
    }
    fn reported(&self, k: usize) -> usize {
        self.tiles() + self.uavs + k
    }
    fn ready(&self, p: usize) -> usize {
        self.tiles() + 2 * self.uavs + p
    }
    fn go(&self) -> usize {
        self.tiles() + 2 * self.uavs + self.tiles() + self.uavs
    }
    fn slots(&self) -> usize {
        self.go() + 1
    }
}

fn parse(args: &[String]) -> Result<Layout, String> {
    let usage = || "usage: wake_ceiling AxB UAVS STEPS [ports]".to_string();
    let (tiles, uavs, steps, ports) = match args {
        [t, u, s] => (t, u, s, false),
        [t, u, s, p] if p == "ports" => (t, u, s, true),
        [_, _, _, p] => return Err(format!("the fourth argument can only be `ports`, not `{p}`; {}", usage())),
        _ => return Err(usage()),
    };
    let (nx, ny) = Tiling::parse_spec(tiles).map_err(|e| e.to_string())?;
    // with ports, swarm-200's map, so that every payload has its size in a swarm-200 run
    let (w, h) = if ports { (SCALE.0, SCALE.1) } else { (nx * 10, ny * 10) };
    let tiling = Tiling::even(w, h, nx, ny, 1).map_err(|e| e.to_string())?;
    let uavs: usize = uavs.parse().map_err(|_| format!("UAVS must be a number, not `{uavs}`"))?;
    let steps: u64 = steps.parse().map_err(|_| format!("STEPS must be a number, not `{steps}`"))?;
    if uavs == 0 || steps == 0 {
        return Err(format!("UAVS ({uavs}) and STEPS ({steps}) must be at least 1"));
    }
    Ok(Layout { tiling, uavs, steps, ports })
}

/// Counted, so that with `WAKE_CEILING_ALLOCS=1` each agent of the `ports` mode says how many
/// allocations a step its ports cost (iceoryx2's own: these agents allocate nothing else per
/// step), to set beside an agent's `allocations_per_step` in a run.
#[global_allocator]
static ALLOC: msgs::alloc::Counting<std::alloc::System> = msgs::alloc::Counting::new(std::alloc::System);

/// With `WAKE_CEILING_ALLOCS=1`, one line on stderr: this agent's allocations a step.
fn say_allocations(role: &str, i: usize, from: u64, steps: u64) {
    if std::env::var_os("WAKE_CEILING_ALLOCS").is_some() {
        eprintln!("allocations a step {role} {i}: {:.1}", (ALLOC.count() - from) as f64 / steps.max(1) as f64);
    }
}

/// The map of `swarm-200`, whose payload sizes the `ports` mode sends.
const SCALE: (i32, i32) = (200, 200);

fn main() {
    // the code in 2 MiB pages, as every process of a run has it (`msgs::ipc::process_setup`)
    msgs::ipc::huge_code();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("--tile") | Some("--uav") => agent(&args),
        _ => parse(&args).and_then(|l| orchestrate(&l, &args)),
    };
    if let Err(e) = result {
        eprintln!("wake_ceiling: {e}");
        std::process::exit(2);
    }
}

/// Children that are killed and reaped when this goes out of scope, also on an error.
struct Children(Vec<std::process::Child>);

impl Drop for Children {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn orchestrate(l: &Layout, args: &[String]) -> Result<(), String> {
    let run = format!("ceiling{}", std::process::id());
    let _lock = ipc::RunLock::acquire(&run).map_err(|e| e.to_string())?;
    let result = (|| {
        let bus = bus(&run, "main", l)?;
        let board = ProgressBoard::open(&bus.cfg.global.prefix.to_string(), l.slots()).map_err(|e| e.to_string())?;
        let listener = bus.listener(&service::orchestrator_event()).map_err(|e| e.to_string())?;
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut kids = Children(Vec::new());
        let roles = l.tiling.tiles().map(|t| ("--tile".to_string(), l.tiling.slot(t))).chain((0..l.uavs).map(|k| ("--uav".to_string(), k)));
        for (role, i) in roles {
            let c = std::process::Command::new(&exe).arg(&role).arg(i.to_string()).args(args).arg(&run).spawn();
            kids.0.push(c.map_err(|e| format!("starting {}: {e}", exe.display()))?);
        }
        let n = kids.0.len();
        // every process says it is ready (board, then a notification)
        let mut waiter = Waiter::new(vec![listener], Duration::from_millis(100)).map_err(|e| e.to_string())?;
        let deadline = Instant::now() + Duration::from_secs(60);
        waiter
            .run(|_, _| -> Result<Flow, ipc::IpcError> {
                let ready = (0..n).filter(|&p| board.read(l.ready(p)) > 0).count();
                Ok(if ready == n || Instant::now() > deadline { Flow::Stop } else { Flow::Continue })
            })
            .map_err(|e| e.to_string())?;
        if (0..n).any(|p| board.read(l.ready(p)) == 0) {
            return Err("not every process was ready within 60 s".into());
        }
        // the CPU the start-up took, left out of the CPU a step
        let startup: f64 = kids.0.iter().filter_map(|c| ipc::cpu_of(c.id())).sum();
        let t0 = Instant::now();
        board.raise(l.go(), 1);
        for t in l.tiling.tiles() {
            ipc::notify(&bus.notifier(&service::tile_event(t)).map_err(|e| e.to_string())?);
        }
        if l.ports {
            // a UAV's first query starts its first step
            for k in 0..l.uavs {
                ipc::notify(&bus.notifier(&service::uav_event(k as u16)).map_err(|e| e.to_string())?);
            }
        }
        let (mut cpu, mut switches) = (0.0, 0u64);
        // Whichever child ends first is reaped first, so one that fails ends the measurement
        // at once (the others would wait for it for ever). A child leaves the guard only once
        // it is reaped: on an error the guard kills every one not yet reaped, and never
        // signals a reaped pid, which may be reused.
        while !kids.0.is_empty() {
            let (pid, st, ru) = wait4_any()?;
            kids.0.retain(|c| c.id() != pid as u32);
            if st != 0 {
                return Err(format!("process {pid} ended with status {st}"));
            }
            cpu += ru.ru_utime.tv_sec as f64
                + ru.ru_utime.tv_usec as f64 * 1e-6
                + ru.ru_stime.tv_sec as f64
                + ru.ru_stime.tv_usec as f64 * 1e-6;
            switches += (ru.ru_nvcsw + ru.ru_nivcsw) as u64;
        }
        print_figures(l, n, t0.elapsed().as_secs_f64(), (cpu - startup, cpu), switches);
        Ok(())
    })();
    ipc::remove_run_files(&run);
    result
}

/// The figures of a measurement: `n` processes ran `l.steps` steps in `s` seconds, using
/// `cpu` seconds of CPU (from the start, and with the start-up) and `switches` context
/// switches.
fn print_figures(l: &Layout, n: usize, s: f64, (cpu, with_startup): (f64, f64), switches: u64) {
    let steps = l.steps as f64;
    println!("processes                  {} ({} tiles, {} UAVs)", n, l.tiles(), l.uavs);
    println!("steps/s                    {:.0} ({} steps in {s:.2} s)", steps / s, l.steps);
    println!(
        "CPU per step               {:.0} us (from the start; {:.0} us with the start-up)",
        cpu / steps * 1e6,
        with_startup / steps * 1e6
    );
    println!("context switches per step  {:.0}", switches as f64 / steps);
    if l.ports {
        let s = scenario();
        let t = TileId::new((l.tiling.nx() / 2) as u16, (l.tiling.ny() / 2) as u16);
        println!(
            "payloads                   query {} B, window {} B, exchange {} B (tile {t}), swarm-200's bounds",
            msgs::bounds::uav_request(),
            msgs::bounds::window_for(&s),
            msgs::bounds::neighbours(&s, &l.tiling, t)
        );
    }
}

fn wait4_any() -> Result<(i32, i32, libc::rusage), String> {
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid out-parameter; -1 waits for any child of this process.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `status` and `ru` are valid out-parameters for the call.
    let pid = unsafe { libc::wait4(-1, &mut status, 0, &mut ru) };
    if pid <= 0 {
        return Err(format!("waiting for the agents: {}", std::io::Error::last_os_error()));
    }
    Ok((pid, status, ru))
}

fn bus(run: &str, node: &str, l: &Layout) -> Result<RunBus, String> {
    Ok(Bus::new_on(run, node, 0).map_err(|e| e.to_string())?.with_limits(Limits::for_run(l.tiles(), l.uavs, 16)))
}

/// On a tick: whether the process that started this one is gone (then it ends too).
fn orphaned(wake: Wake) -> bool {
    wake == Wake::Tick && std::os::unix::process::parent_id() == 1
}

/// A tile or a UAV: `--tile I` or `--uav K`, then the layout and the run's name.
fn agent(args: &[String]) -> Result<(), String> {
    let [role, i, layout @ .., run] = args else { return Err("agent: missing arguments".into()) };
    let l = parse(layout)?;
    let i: usize = i.parse().map_err(|_| format!("bad index `{i}`"))?;
    if l.ports {
        return ports_agent(role, i, &l, run);
    }
    let bus = bus(run, &format!("{}{i}", &role[2..]), &l)?;
    let board = ProgressBoard::open(&bus.cfg.global.prefix.to_string(), l.slots()).map_err(|e| e.to_string())?;
    let main = bus.notifier(&service::orchestrator_event()).map_err(|e| e.to_string())?;
    if role == "--uav" {
        return wake_uav(&bus, &board, &main, &l, i);
    }
    wake_tile(&bus, &board, &main, &l, i)
}

/// UAV `i` without `ports`: each step, once its tile has served it, it reports and wakes
/// the tile.
fn wake_uav(bus: &RunBus, board: &ProgressBoard, main: &ipc::Notifier, l: &Layout, i: usize) -> Result<(), String> {
    let e = |e: ipc::IpcError| e.to_string();
    let home = l.home(i);
    let mut waiter = Waiter::new(vec![bus.listener(&service::uav_event(i as u16)).map_err(e)?], ipc::AGENT_TICK).map_err(e)?;
    let tile = bus.notifier(&service::tile_event(home)).map_err(e)?;
    board.raise(l.ready(l.tiles() + i), 1);
    ipc::notify(main);
    let mut step = 1;
    waiter
        .run(|wake, _| -> Result<Flow, ipc::IpcError> {
            if wake == Wake::Terminate || orphaned(wake) {
                return Ok(Flow::Stop);
            }
            if board.read(l.served(i)) < step {
                return Ok(Flow::Continue);
            }
            board.raise(l.reported(i), step);
            ipc::notify(&tile);
            step += 1;
            Ok(if step > l.steps { Flow::Stop } else { Flow::Progressed })
        })
        .map_err(e)?;
    Ok(())
}

/// Tile `i` without `ports`: serves its UAVs, waits for their reports, publishes its
/// progress, and waits for its neighbours before the next step.
fn wake_tile(bus: &RunBus, board: &ProgressBoard, main: &ipc::Notifier, l: &Layout, i: usize) -> Result<(), String> {
    let e = |e: ipc::IpcError| e.to_string();
    let t = TileWiring::open(bus, l, i)?;
    let (me, mine) = (t.me, &t.mine);
    let mut waiter = Waiter::new(vec![bus.listener(&service::tile_event(me)).map_err(e)?], ipc::AGENT_TICK).map_err(e)?;
    board.raise(l.ready(i), 1);
    ipc::notify(main);
    // 0: serve step `step`; 1: wait for the reports; 2: wait for the neighbours
    let (mut step, mut phase) = (1u64, 0);
    waiter
        .run(|wake, _| -> Result<Flow, ipc::IpcError> {
            if wake == Wake::Terminate || orphaned(wake) {
                return Ok(Flow::Stop);
            }
            if board.read(l.go()) == 0 {
                return Ok(Flow::Continue);
            }
            let before = (step, phase);
            loop {
                match phase {
                    0 => {
                        for (&k, ev) in mine.iter().zip(&t.uav_events) {
                            board.raise(l.served(k), step);
                            ipc::notify(ev);
                        }
                        phase = 1;
                    }
                    1 if mine.iter().all(|&k| board.read(l.reported(k)) >= step) => {
                        t.publish(board, l, step);
                        phase = 2;
                    }
                    2 if t.neighbours.iter().all(|&n| board.read(l.progress(n)) >= step) => {
                        if step == l.steps {
                            return Ok(Flow::Stop);
                        }
                        step += 1;
                        phase = 0;
                    }
                    _ => break,
                }
            }
            Ok(if (step, phase) != before { Flow::Progressed } else { Flow::Continue })
        })
        .map_err(e)?;
    Ok(())
}

/// A tile's place in the step, the same in both modes: its UAVs, its neighbours and the
/// tiles two away through each, and the notifiers that wake them.
struct TileWiring {
    me: TileId,
    mine: Vec<usize>,
    neighbours: Vec<TileId>,
    second: Vec<Vec<TileId>>,
    uav_events: Vec<ipc::Notifier>,
    neighbour_events: Vec<ipc::Notifier>,
}

impl TileWiring {
    fn open(bus: &RunBus, l: &Layout, i: usize) -> Result<TileWiring, String> {
        let e = |e: ipc::IpcError| e.to_string();
        let me = l.tiling.tiles().nth(i).ok_or_else(|| format!("no tile {i}"))?;
        let mine: Vec<usize> = (0..l.uavs).filter(|&k| l.home(k) == me).collect();
        let neighbours = l.tiling.neighbours(me);
        let second = neighbours.iter().map(|&n| l.tiling.neighbours(n).into_iter().filter(|&m| m != me).collect()).collect();
        let uav_events = mine.iter().map(|&k| bus.notifier(&service::uav_event(k as u16))).collect::<Result<Vec<_>, _>>().map_err(e)?;
        let neighbour_events =
            neighbours.iter().map(|&n| bus.notifier(&service::tile_event(n))).collect::<Result<Vec<_>, _>>().map_err(e)?;
        Ok(TileWiring { me, mine, neighbours, second, uav_events, neighbour_events })
    }

    /// Raise this tile's progress to `step` and wake each neighbour whose input is then
    /// complete (`progress::completes`), as a place agent does after its exchange.
    fn publish(&self, board: &ProgressBoard, l: &Layout, step: u64) {
        let read = |t: TileId| board.read(l.progress(t));
        board.raise(l.progress(self.me), step);
        for (j, &n) in self.neighbours.iter().enumerate() {
            if completes(step, read(n), self.second[j].iter().map(|&m| read(m))) {
                ipc::notify(&self.neighbour_events[j]);
            }
        }
    }
}

fn scenario() -> msgs::Scenario {
    msgs::Scenario::preset("swarm-200").expect("swarm-200 is a preset")
}

/// Read every byte, as a decoder would.
fn touch(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |a, &b| a.wrapping_add(b))
}

/// The `ports` mode: the same wake-ups, and the data of a step over the run's own services
/// with swarm-200's payload sizes (the bounds the run sizes its samples by), still no model
/// and no encoding. A UAV asks its tile (request-response, `tile_requests`) and is answered
/// with a window; a tile whose UAVs have all asked again publishes its exchange
/// (`tile_neighbours`) to its neighbours' subscribers, raises its progress on the board and
/// wakes the neighbours whose input is complete; a tile that has every neighbour's exchange
/// of the step serves the next one. UAVs stay on their home tile, so no port is opened
/// mid-run: a run also pays for a UAV's first visit to a tile.
fn ports_agent(role: &str, i: usize, l: &Layout, run: &str) -> Result<(), String> {
    let e = |e: ipc::IpcError| e.to_string();
    let s = scenario();
    let bus = bus(run, &format!("{}{i}", &role[2..]), l)?;
    let board = ProgressBoard::open(&bus.cfg.global.prefix.to_string(), l.slots()).map_err(|e| e.to_string())?;
    let main = bus.notifier(&service::orchestrator_event()).map_err(e)?;
    let from = ALLOC.count();
    let r = if role == "--uav" { ports_uav(&bus, &board, &main, l, i, &s) } else { ports_tile(&bus, &board, &main, l, i, &s) };
    say_allocations(&role[2..], i, from, l.steps);
    r
}

/// UAV `i` of the `ports` mode: asks its tile, and once answered asks again (the report of
/// the step served and the next query, as one request).
fn ports_uav(bus: &RunBus, board: &ProgressBoard, main: &ipc::Notifier, l: &Layout, i: usize, s: &msgs::Scenario) -> Result<(), String> {
    let e = |e: ipc::IpcError| e.to_string();
    let home = l.home(i);
    let mut waiter = Waiter::new(vec![bus.listener(&service::uav_event(i as u16)).map_err(e)?], ipc::AGENT_TICK).map_err(e)?;
    let tile = bus.notifier(&service::tile_event(home)).map_err(e)?;
    let client = bus.client(&service::tile_requests(s, home)).map_err(e)?;
    let query = vec![1u8; msgs::bounds::uav_request()];
    board.raise(l.ready(l.tiles() + i), 1);
    ipc::notify(main);
    // the step whose window is awaited, and its pending reply
    let (mut step, mut reply, mut sum): (u64, Option<ipc::Reply<msgs::service::Raw>>, u8) = (1, None, 0);
    waiter
        .run(|wake, _| -> Result<Flow, ipc::IpcError> {
            if wake == Wake::Terminate || orphaned(wake) {
                return Ok(Flow::Stop);
            }
            if board.read(l.go()) == 0 {
                return Ok(Flow::Continue);
            }
            if step > l.steps {
                // the last report is in once the tile has published the last step (a
                // request whose client is gone would be dropped unread)
                return Ok(if board.read(l.progress(home)) >= l.steps { Flow::Stop } else { Flow::Continue });
            }
            let answered = match &reply {
                None => true,
                Some(r) => r.receive_bytes(|b: &[u8]| sum = sum.wrapping_add(touch(b)))? > 0,
            };
            if !answered {
                return Ok(Flow::Continue);
            }
            if reply.is_some() {
                step += 1;
            }
            // the report of the step just served and the next query, as one request
            reply = Some(client.request_bytes(&query)?);
            ipc::notify(&tile);
            Ok(Flow::Progressed)
        })
        .map_err(e)?;
    std::hint::black_box(sum);
    Ok(())
}

/// Tile `i` of the `ports` mode: answers its UAVs with windows, publishes its exchange once
/// they have all asked again, and serves the next step once it has every neighbour's.
fn ports_tile(bus: &RunBus, board: &ProgressBoard, main: &ipc::Notifier, l: &Layout, i: usize, s: &msgs::Scenario) -> Result<(), String> {
    let e = |e: ipc::IpcError| e.to_string();
    let t = TileWiring::open(bus, l, i)?;
    let (me, mine, neighbours) = (t.me, &t.mine, &t.neighbours);
    let server = bus.server(&service::tile_requests(s, me)).map_err(e)?;
    let publisher = bus.publisher(&service::tile_neighbours(s, &l.tiling, me)).map_err(e)?;
    let inputs =
        neighbours.iter().map(|&n| bus.subscriber(&service::tile_neighbours(s, &l.tiling, n))).collect::<Result<Vec<_>, _>>().map_err(e)?;
    let window = vec![2u8; msgs::bounds::window_for(s)];
    let exchange = vec![3u8; msgs::bounds::neighbours(s, &l.tiling, me)];
    let mut waiter = Waiter::new(vec![bus.listener(&service::tile_event(me)).map_err(e)?], ipc::AGENT_TICK).map_err(e)?;
    board.raise(l.ready(i), 1);
    ipc::notify(main);
    // 0: serve step `step` (every UAV has asked); 1: wait for every UAV to ask again;
    // 2: wait for every neighbour's exchange of the step
    let (mut step, mut phase, mut sum) = (1u64, 0, 0u8);
    let mut pending = Vec::new();
    let mut got = vec![0u64; neighbours.len()];
    waiter
        .run(|wake, _| -> Result<Flow, ipc::IpcError> {
            if wake == Wake::Terminate || orphaned(wake) {
                return Ok(Flow::Stop);
            }
            if board.read(l.go()) == 0 {
                return Ok(Flow::Continue);
            }
            let before = (step, phase);
            loop {
                // read after every own publication too: a neighbour that published before
                // this tile raised its progress does not wake it (`progress::completes`)
                while let Some(r) = server.receive_raw()? {
                    sum = sum.wrapping_add(touch(r.payload()));
                    pending.push(r);
                }
                for (g, sub) in got.iter_mut().zip(&inputs) {
                    sub.for_each_sample(|b| {
                        sum = sum.wrapping_add(touch(b));
                        *g += 1;
                    })?;
                }
                match phase {
                    0 if pending.len() == mine.len() => {
                        // every answer before any wake-up: requests come in any order
                        for r in pending.drain(..) {
                            r.respond_bytes(&window)?;
                        }
                        t.uav_events.iter().for_each(ipc::notify);
                        phase = 1;
                    }
                    1 if pending.len() == mine.len() => {
                        publisher.send_bytes(&exchange)?;
                        t.publish(board, l, step);
                        if step == l.steps {
                            // let the reports go before the UAVs may leave: a request still
                            // held when its client is gone counts against the server's few
                            // expired connections
                            pending.clear();
                            t.uav_events.iter().for_each(ipc::notify);
                        }
                        phase = 2;
                    }
                    2 if got.iter().all(|&g| g >= step) => {
                        if step == l.steps {
                            return Ok(Flow::Stop);
                        }
                        step += 1;
                        phase = 0;
                    }
                    _ => break,
                }
            }
            Ok(if (step, phase) != before { Flow::Progressed } else { Flow::Continue })
        })
        .map_err(e)?;
    std::hint::black_box(sum);
    Ok(())
}
