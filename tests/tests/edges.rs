//! The edges of a run: a full run over two hosts, many hosts, other local users, signals
//! other than INT and TERM, odd names and what a killed orchestrator or a watcher with no
//! run leave behind. Each test is a real run, as a user would start it.

use crate::common::*;
use std::io::{Read, Write};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The uid and gid of `nobody`, a user other than the one running the tests.
const NOBODY: u32 = 65534;

fn is_root() -> bool {
    // SAFETY: getuid has no preconditions.
    unsafe { libc::getuid() == 0 }
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: a pid of a process this test started.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0, "kill({pid}, {sig})");
}

fn wait_recorded(dir: &Path, at: usize) {
    let t = Instant::now();
    while recorded(dir) < at {
        assert!(t.elapsed() < Duration::from_secs(60), "stuck at {} steps, waiting for {at}", recorded(dir));
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Every file of a folder ends with a newline: no line was cut by the way the run ended.
fn whole_lines(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.ends_with(".csv") || name.ends_with(".jsonl")) {
            continue;
        }
        let bytes = std::fs::read(e.path()).unwrap();
        assert!(
            bytes.is_empty() || bytes.ends_with(b"\n"),
            "{name} ends mid-line: {:?}",
            String::from_utf8_lossy(&bytes[bytes.len().saturating_sub(80)..])
        );
    }
}

/// Wait up to `within` until run `run` has no iceoryx2 file left.
fn no_files_within(run: &str, within: Duration) {
    let t = Instant::now();
    while !leftover_shm(run).is_empty() {
        assert!(t.elapsed() < within, "{} iceoryx2 files left after {within:?}: {:?}", leftover_shm(run).len(), leftover_shm(run));
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// A process group this test started (`sh -c ...` and whatever it starts), killed as a whole
/// when dropped.
struct Group(std::process::Child);

impl Group {
    fn spawn(mut cmd: Command) -> Group {
        Group(cmd.process_group(0).stdin(Stdio::null()).spawn().expect("spawn"))
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        // SAFETY: the group of a child this test started (its pid is the group id).
        unsafe { libc::kill(-(self.0.id() as i32), libc::SIGKILL) };
        let _ = self.0.wait();
    }
}

/// A folder `nobody` may write to (for a run of another user).
fn nobodys_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarm-tests-{}-{test}-nobody", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::chown(&d, Some(NOBODY), Some(NOBODY)).unwrap();
    d
}

/// A folder `nobody` can run the four binaries from: the build's own if `nobody` may enter
/// it, or else copies in `dir`.
fn bins_for_nobody(dir: &Path) -> PathBuf {
    let own = bin_dir().to_path_buf();
    let probe =
        Command::new("sh").args(["-c", &format!("test -x '{}'", own.join("orchestrator").display())]).uid(NOBODY).gid(NOBODY).status();
    if probe.is_ok_and(|s| s.success()) {
        return own;
    }
    let copy = dir.join("bin");
    std::fs::create_dir_all(&copy).unwrap();
    for b in ["orchestrator", "place-agent", "uav-agent", "gateway"] {
        std::fs::copy(own.join(b), copy.join(b)).unwrap();
    }
    copy
}

// ---- 0: a full run over two hosts ----------------------------------------------------------

/// paper-100 over two hosts runs its full 10,000 steps (it once died at step 6687: the
/// gateway's proxy clients of a tile plus the tile's local UAVs outgrew the tile's service)
/// and writes the in-process folder; no proxy is ever refused on the way.
#[test]
fn paper_100_runs_to_its_full_length_over_two_hosts() {
    let test = "full_two_hosts";
    let d = tmp_dir(test);
    let args = ["--scenario", "paper-100"];
    in_process_run(&args, &d.join("in"));
    let run = run_name(test);
    let out = d.join("multi");
    let mut v = args.to_vec();
    v.extend(["--tiles", "4x4", "--hosts", "2"]);
    let mut g = start_run(&run, &v, &out);
    let st = wait_run(&mut g, &out, Duration::from_secs(600), test);
    let err = g.children[0].stderr.take().map(|e| read_for(e, Duration::from_secs(10))).unwrap_or_default();
    assert!(st.success(), "the full run over two hosts failed:\n{}", tail(&err, 30));
    assert!(!err.contains("ExceedsMaxSupportedClients"), "a port was refused on the way:\n{}", tail(&err, 30));
    assert_same_run(&d.join("in"), &out);
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

fn tail(s: &str, n: usize) -> String {
    let l: Vec<&str> = s.lines().rev().take(n).collect();
    l.into_iter().rev().collect::<Vec<_>>().join("\n")
}

// ---- 1: a scenario name or an event that breaks the page -----------------------------------

/// The text of every inline `<script>` block of a page.
fn script_blocks(page: &str) -> Vec<String> {
    let lower = page.to_ascii_lowercase();
    let mut v = Vec::new();
    let mut at = 0;
    while let Some(open) = lower[at..].find("<script") {
        let start = at + open;
        let body = start + lower[start..].find('>').expect("a closed <script> tag") + 1;
        let end = body + lower[body..].find("</script").expect("a </script>");
        v.push(page[body..end].to_string());
        at = end + 1;
    }
    v
}

/// No inline script block holds what would end it or switch the parser's state: `<!--`,
/// `<script` or `</script`, whatever the run put into it.
fn assert_scripts_intact(page: &Path) {
    let html = std::fs::read_to_string(page).unwrap();
    let blocks = script_blocks(&html);
    assert!(blocks.len() >= 2, "{} holds {} script blocks", page.display(), blocks.len());
    for b in &blocks {
        let l = b.to_ascii_lowercase();
        for bad in ["<!--", "<script", "</script", "\u{2028}", "\u{2029}"] {
            assert!(!l.contains(bad), "a script block of {} holds {bad:?}", page.display());
        }
    }
}

#[test]
fn a_scenario_name_or_an_event_cannot_break_the_page() {
    let d = tmp_dir("page_names");
    let scenario = d.join("odd.toml");
    let base = Command::new(exe("orchestrator")).args(["scenario", "paper-50"]).output().unwrap();
    assert!(base.status.success());
    let toml = String::from_utf8(base.stdout).unwrap();
    let toml: String = toml
        .lines()
        .map(|l| if l.starts_with("name") { "name = \"<!--<script>\u{2028}&\"".to_string() } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&scenario, toml + "\n").unwrap();
    let out = d.join("run");
    let o = run_to_end(
        orchestrator(&["--in-process", "--scenario", scenario.to_str().unwrap(), "--steps", "60", "--out", out.to_str().unwrap()]),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_scripts_intact(&out.join("view.html"));
    // a crafted event line in the folder: the page is written from it as it stands
    let mut ev = std::fs::OpenOptions::new().append(true).open(out.join("events.jsonl")).unwrap();
    writeln!(ev, r#"{{"agent":"<!--<script>","event":"agent_died","pid":7,"status":"<script>","step":3}}"#).unwrap();
    drop(ev);
    let o = Command::new(exe("orchestrator")).args(["view", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_scripts_intact(&out.join("view.html"));
    let _ = std::fs::remove_dir_all(&d);
}

// ---- 2: run names too long for iceoryx2 ----------------------------------------------------

/// Whether `orchestrator plan-agents` accepts `name` as a run name (with `extra` options).
fn accepts(name: &str, extra: &[&str], out: &Path) -> bool {
    let mut c = Command::new(exe("orchestrator"));
    c.args(["plan-agents", "--scenario", "paper-50", "--run-name", name, "--out", out.to_str().unwrap()]).args(extra);
    let o = c.output().unwrap();
    match o.status.code() {
        Some(0) => true,
        Some(2) => false,
        other => panic!("plan-agents exited {other:?}: {}", String::from_utf8_lossy(&o.stderr)),
    }
}

/// The longest run name every check accepts (with `extra`) runs; one character more is
/// refused up front: exit 2, no folder, no file.
fn longest_name_runs(test: &str, extra: &[&str]) {
    let d = tmp_dir(test);
    let probe = d.join("probe");
    let stem = format!("t{}_", std::process::id());
    let len = (stem.len()..=80)
        .take_while(|&n| accepts(&format!("{stem}{}", "e".repeat(n - stem.len())), extra, &probe))
        .last()
        .expect("a short name is accepted");
    assert!(len >= 24, "only names up to {len} characters are accepted");
    let longest = format!("{stem}{}", "e".repeat(len - stem.len()));
    let out = d.join("longest");
    let mut a = vec!["--scenario", "paper-50", "--steps", "30", "--tiles", "2x1", "--run-name", &longest, "--out", out.to_str().unwrap()];
    a.extend_from_slice(extra);
    let mut g = Guard::default();
    g.own_run(&longest);
    g.own_run(&format!("{longest}e"));
    let o = run_to_end(orchestrator(&a), Duration::from_secs(120));
    assert!(o.status.success(), "a {len}-character run name was accepted but the run failed: {}", String::from_utf8_lossy(&o.stderr));
    let too_long = format!("{longest}e");
    let out2 = d.join("too-long");
    let mut a = vec!["--scenario", "paper-50", "--steps", "30", "--tiles", "2x1", "--run-name", &too_long, "--out", out2.to_str().unwrap()];
    a.extend_from_slice(extra);
    let o = run_to_end(orchestrator(&a), Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&too_long), "the error does not name the run name: {err}");
    assert!(!out2.exists(), "a refused run made its folder");
    assert!(leftover_shm(&too_long).is_empty(), "{:?}", leftover_shm(&too_long));
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_longest_accepted_run_name_runs() {
    longest_name_runs("long_name", &[]);
}

#[test]
fn the_longest_accepted_run_name_runs_over_hosts() {
    longest_name_runs("long_name_hosts", &["--hosts", "2"]);
}

// ---- 3: every accepted --hosts value runs --------------------------------------------------

fn many_hosts(hosts: &str) {
    let test = format!("hosts{hosts}");
    let d = tmp_dir(&test);
    let tiles = format!("{hosts}x1");
    let width = format!("width={}", hosts.parse::<u32>().unwrap() * 10);
    let args = ["--scenario", "paper-50", "--steps", "40", "--param", &width];
    in_process_run(&args, &d.join("in"));
    let run = run_name(&test);
    let out = d.join("multi");
    let mut v = args.to_vec();
    v.extend(["--tiles", &tiles, "--hosts", hosts]);
    let mut g = start_run(&run, &v, &out);
    let st = wait_run(&mut g, &out, Duration::from_secs(300), &test);
    assert!(st.success(), "a run over {hosts} hosts failed");
    assert_same_run(&d.join("in"), &out);
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sixteen_hosts_run() {
    many_hosts("16");
}

#[test]
fn twelve_hosts_run() {
    many_hosts("12");
}

// ---- 4-6: other local users ----------------------------------------------------------------

/// Every file and folder of a run, wherever iceoryx2 keeps them, is writable by its owner
/// only, and so is every folder above them that the run made.
#[test]
fn no_file_of_a_run_is_writable_by_another_user() {
    let run = run_name("modes");
    let d = tmp_dir("modes");
    let out = d.join("run");
    let mut g = start_run(&run, &["--scenario", "paper-50", "--steps", "1500", "--tiles", "2x2"], &out);
    wait_recorded(&out, 50);
    let files = leftover_shm(&run);
    assert!(files.len() > 10, "{files:?}");
    for f in &files {
        let m = std::fs::metadata(f).unwrap();
        assert_eq!(m.mode() & 0o022, 0, "{f} has mode {:o}", m.mode() & 0o7777);
        // a file below /dev/shm's own level lies in a folder of this user that nobody else
        // may enter (the folders inside it may be iceoryx2's 0750)
        let mut p = Path::new(f).parent();
        let mut private = Path::new(f).parent() == Some(Path::new("/dev/shm"));
        while let Some(dir) = p.filter(|d| *d != Path::new("/dev/shm") && *d != Path::new("/")) {
            let m = std::fs::symlink_metadata(dir).unwrap();
            // SAFETY: geteuid has no preconditions.
            private |= m.mode() & 0o077 == 0 && m.uid() == unsafe { libc::geteuid() };
            p = dir.parent();
        }
        assert!(private, "{f} lies in no private folder of this user");
    }
    if is_root() {
        // and as another user: not one of them can be opened for writing (the names on
        // standard input: a run has too many files for one argument)
        use std::io::Write;
        let mut sh = Command::new("sh")
            .args(["-c", "while IFS= read -r f; do [ -w \"$f\" ] && echo \"$f\"; done; true"])
            .uid(NOBODY)
            .gid(NOBODY)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = sh.stdin.take().unwrap();
        for f in &files {
            writeln!(stdin, "{f}").unwrap();
        }
        drop(stdin);
        let o = sh.wait_with_output().unwrap();
        let writable = String::from_utf8_lossy(&o.stdout);
        assert!(writable.trim().is_empty(), "another user may write: {writable}");
    }
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "modes");
    assert!(st.success());
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

/// A file another user put in the run's namespace before the run (16 random bytes as the
/// node counter iceoryx2 shares between a run's processes) neither stops the run nor its
/// replacements; the run writes the in-process folder.
#[test]
fn a_file_planted_by_another_user_does_not_break_a_run() {
    if !is_root() {
        eprintln!("skipped: needs root to plant a file as another user");
        return;
    }
    let run = run_name("planted");
    let d = tmp_dir("planted");
    let prefix = msgs::service::iox_prefix(&run);
    let planted = PathBuf::from("/dev/shm").join(format!("{prefix}node.0_10_0.global_mgmt"));
    let noise: Vec<u8> = (0..16u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8 ^ std::process::id() as u8).collect();
    std::fs::write(&planted, noise).unwrap();
    std::fs::set_permissions(&planted, std::fs::Permissions::from_mode(0o666)).unwrap();
    std::os::unix::fs::chown(&planted, Some(NOBODY), Some(NOBODY)).unwrap();
    let args = ["--scenario", "paper-50", "--steps", "400", "--tiles", "2x2"];
    in_process_run(&args, &d.join("in"));
    let out = d.join("multi");
    let mut g = start_run(&run, &args, &out);
    wait_recorded(&out, 100);
    // a replacement must get a node too
    let pid = place_pid(&out, "1,0").expect("tile 1,0 is running");
    signal(pid, libc::SIGKILL);
    let st = wait_run(&mut g, &out, Duration::from_secs(180), "planted");
    assert!(st.success(), "a planted file broke the run");
    assert_same_run(&d.join("in"), &out);
    drop(g);
    let _ = std::fs::remove_file(&planted);
    let _ = std::fs::remove_dir_all(&d);
}

/// Another user cannot block a run name: `nobody` takes a lock on every file of that name it
/// can open (after the name was used once), and the name still runs.
#[test]
fn another_user_cannot_block_a_run_name() {
    if !is_root() {
        eprintln!("skipped: needs root to act as another user");
        return;
    }
    let run = run_name("blocked");
    let d = tmp_dir("blocked");
    let args = ["--scenario", "paper-50", "--steps", "20", "--tiles", "2x1", "--run-name", &run];
    let mut first = args.to_vec();
    let o1 = d.join("first");
    first.extend(["--out", o1.to_str().unwrap()]);
    let o = run_to_end(orchestrator(&first), Duration::from_secs(120));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = format!(
        "for f in $(find /tmp /dev/shm /run -name '*{run}*' 2>/dev/null); do flock -n \"$f\" sleep 60 & done; sleep 1; echo locked; wait"
    );
    let mut sh = Command::new("sh");
    sh.args(["-c", &script]).uid(NOBODY).gid(NOBODY).stdout(Stdio::piped()).stderr(Stdio::null());
    let mut holder = Group::spawn(sh);
    let mut line = [0u8; 6];
    let _ = holder.0.stdout.take().unwrap().read_exact(&mut line);
    let mut second = args.to_vec();
    let o2 = d.join("second");
    second.extend(["--out", o2.to_str().unwrap()]);
    let o = run_to_end(orchestrator(&second), Duration::from_secs(120));
    assert!(o.status.success(), "another user blocked the run name: {}", String::from_utf8_lossy(&o.stderr));
    drop(holder);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

/// A second user runs multi-process runs on a machine where root has run them.
#[test]
fn a_second_user_can_run_after_root() {
    if !is_root() {
        eprintln!("skipped: needs root to act as another user");
        return;
    }
    // root first, so that whatever root's runs make exists
    let d = tmp_dir("second_user");
    let rooted = run_name("rooted");
    let o = run_to_end(
        orchestrator(&[
            "--scenario",
            "paper-50",
            "--steps",
            "10",
            "--tiles",
            "2x1",
            "--run-name",
            &rooted,
            "--out",
            d.join("root").to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mine = nobodys_dir("second_user");
    let run = run_name("nobody");
    let bins = bins_for_nobody(&mine);
    let mut c = Command::new(bins.join("orchestrator"));
    c.arg("run").arg("--quiet").arg("--bin-dir").arg(&bins).args([
        "--scenario",
        "paper-50",
        "--steps",
        "30",
        "--tiles",
        "2x1",
        "--run-name",
        &run,
        "--out",
        mine.join("run").to_str().unwrap(),
    ]);
    c.uid(NOBODY).gid(NOBODY).env("HOME", &mine).env_remove("RUST_LOG");
    let o = run_to_end(c, Duration::from_secs(120));
    assert!(o.status.success(), "nobody's run failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(mine.join("run").join("summary.json").exists());
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&mine);
    let _ = std::fs::remove_dir_all(&d);
}

// ---- 7: signals that would end a process at once ---------------------------------------------

/// Each signal whose default action ends a process stops a multi-process run the way SIGTERM
/// does: an exit code (no death by the signal), whole lines, no file left.
#[test]
fn hangup_and_timer_signals_stop_a_multi_process_run_cleanly() {
    for (sig, name) in
        [(libc::SIGHUP, "hup"), (libc::SIGALRM, "alrm"), (libc::SIGXCPU, "xcpu"), (libc::SIGVTALRM, "vtalrm"), (libc::SIGPROF, "prof")]
    {
        let test = format!("sig_{name}");
        let run = run_name(&test);
        let d = tmp_dir(&test);
        let out = d.join("run");
        let mut g = start_run(&run, &["--scenario", "paper-50", "--steps", "100000", "--tiles", "2x2"], &out);
        wait_recorded(&out, 30);
        signal(g.children[0].id() as i32, sig);
        let st = g.wait(0, Duration::from_secs(30)).unwrap_or_else(|| panic!("{name}: the run did not stop"));
        assert!(st.code().is_some_and(|c| c != 0), "{name}: the orchestrator ended with {st:?}, not a non-zero exit code");
        whole_lines(&out);
        drop(g);
        no_files_within(&run, Duration::from_secs(15));
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// An in-process run stops on SIGTERM, SIGHUP and on SIGINT also when started with SIGINT
/// ignored (a script's background job): an exit code, whole lines.
#[test]
fn an_in_process_run_stops_cleanly_on_signals() {
    for (sig, name, ignore_int) in [(libc::SIGTERM, "term", false), (libc::SIGHUP, "hup", false), (libc::SIGINT, "int_bg", true)] {
        let d = tmp_dir(&format!("inproc_{name}"));
        let out = d.join("run");
        let mut c = orchestrator(&["--in-process", "--scenario", "paper-100", "--steps", "1000000", "--out", out.to_str().unwrap()]);
        c.stdout(Stdio::null()).stderr(Stdio::null());
        if ignore_int {
            // SAFETY: only async-signal-safe calls between fork and exec.
            unsafe {
                c.pre_exec(|| {
                    libc::signal(libc::SIGINT, libc::SIG_IGN);
                    Ok(())
                });
            }
        }
        let mut g = Guard::default();
        g.spawn(c);
        wait_recorded(&out, 200);
        signal(g.children[0].id() as i32, sig);
        let st = g.wait(0, Duration::from_secs(30)).unwrap_or_else(|| panic!("{name}: the in-process run did not stop"));
        assert!(st.code().is_some_and(|c| c != 0), "{name}: the in-process run ended with {st:?}, not a non-zero exit code");
        whole_lines(&out);
        drop(g);
        let _ = std::fs::remove_dir_all(&d);
    }
}

// ---- 8: every key is checked, whatever the mission -------------------------------------------

#[test]
fn navigation_keys_are_checked_in_a_detection_scenario() {
    let d = tmp_dir("nav_keys");
    for key in ["rho", "sensor_ld", "flock_h", "flock_eps", "c1", "c2", "comm_r", "v_max", "nav_e", "nav_g", "nav_d"] {
        for bad in ["nan", "inf", "-1"] {
            let param = format!("{key}={bad}");
            let out = d.join(format!("{key}-{bad}"));
            let o = Command::new(exe("orchestrator"))
                .args([
                    "run",
                    "--in-process",
                    "--scenario",
                    "paper-50",
                    "--steps",
                    "5",
                    "--quiet",
                    "--param",
                    &param,
                    "--out",
                    out.to_str().unwrap(),
                ])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{param} was accepted: {err}");
            assert!(err.contains(key), "the error for {param} does not name {key}: {err}");
            assert!(!out.exists(), "{param}: a refused run made its folder");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

// ---- 9-10: what is left behind ---------------------------------------------------------------

#[test]
fn a_watcher_with_no_run_leaves_no_file() {
    let run = run_name("nosuch");
    let o = run_to_end(
        {
            let mut c = Command::new(exe("orchestrator"));
            c.args(["watch", &run, "--port", "0", "--wait-s", "1"]);
            c
        },
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(leftover_shm(&run).is_empty(), "a watcher with no run left {:?}", leftover_shm(&run));
}

/// A SIGKILLed orchestrator's agents end, and the last of them removes the run's files.
#[test]
fn a_killed_orchestrator_leaves_no_file() {
    let run = run_name("orch_killed");
    let d = tmp_dir("orch_killed");
    let out = d.join("run");
    let mut g = start_run(&run, &["--scenario", "paper-100", "--steps", "100000", "--tiles", "2x2"], &out);
    wait_recorded(&out, 100);
    let _ = g.children[0].kill();
    let _ = g.children[0].wait();
    // the guard's own clean-up must not be what removes them
    g.runs.clear();
    no_files_within(&run, Duration::from_secs(15));
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

// ---- the live view and bad output folders ------------------------------------------------------

/// One HTTP/1.1 request with `host` as its Host header; the status code.
fn status_with_host(port: u16, host: &str) -> u16 {
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(s, "GET / HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").unwrap();
    let mut r = Vec::new();
    let _ = s.read_to_end(&mut r);
    let r = String::from_utf8_lossy(&r);
    r.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or_else(|| panic!("no status line in `{r}`"))
}

#[test]
fn the_live_view_answers_only_its_own_host_names() {
    let run = run_name("hosthdr");
    let d = tmp_dir("hosthdr");
    let out = d.join("run");
    let mut g = start_run(&run, &["--scenario", "paper-50", "--steps", "100000", "--tiles", "2x1"], &out);
    let mut c = Command::new(exe("orchestrator"));
    c.args(["watch", &run, "--port", "0", "--wait-s", "30"]).stdout(Stdio::piped()).stderr(Stdio::null());
    g.spawn(c);
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(g.children[1].stdout.take().unwrap()), &mut line).unwrap();
    let port: u16 = line.trim().trim_end_matches('/').rsplit(':').next().unwrap().parse().unwrap();
    for ok in [format!("127.0.0.1:{port}"), format!("localhost:{port}"), format!("[::1]:{port}"), "localhost".to_string()] {
        assert_eq!(status_with_host(port, &ok), 200, "Host: {ok}");
    }
    for bad in [format!("evil.example:{port}"), "attacker.test".to_string(), format!("127.0.0.1.evil.example:{port}")] {
        let s = status_with_host(port, &bad);
        assert!((400..500).contains(&s), "Host: {bad} got {s}");
    }
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_folder_that_cannot_be_written_is_bad_input() {
    let d = tmp_dir("bad_out");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let ro = d.join("read-only");
    std::fs::create_dir_all(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let mut cases: Vec<(String, bool)> = vec![
        (file.join("sub").display().to_string(), false),
        (file.display().to_string(), false),
        ("/proc/self/swarm-run".to_string(), false),
    ];
    // root writes into a mode-555 folder anyway: that case is another user's
    cases.push((ro.join("run").display().to_string(), is_root()));
    let nobodys = nobodys_dir("bad_out");
    let bins = if is_root() { bins_for_nobody(&nobodys) } else { bin_dir().to_path_buf() };
    for (out, as_nobody) in cases {
        let mut c = Command::new(if as_nobody { bins.join("orchestrator") } else { exe("orchestrator") });
        c.args(["run", "--in-process", "--scenario", "paper-50", "--steps", "5", "--quiet", "--out", &out]);
        if as_nobody {
            c.uid(NOBODY).gid(NOBODY);
        }
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--out {out}: {err}");
        assert!(err.contains(&out) || err.contains(out.rsplit('/').nth(1).unwrap_or("")), "the error does not name {out}: {err}");
    }
    let _ = std::fs::remove_dir_all(&nobodys);
    let _ = std::fs::remove_dir_all(&d);
}
