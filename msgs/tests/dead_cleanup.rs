//! The dead-node cleanup returns, and removes the connection, when the dead process was
//! killed while it created a connection: between `shm_open` and `ftruncate`, which leaves a
//! zero-sized, write-only segment that never grows. Unpatched, iceoryx2-cal's open waits on
//! such a segment for ever, and the orchestrator's supervisor with it
//! (docs/upstream-iceoryx2-zero-size-open.md).
//!
//! Its own `main` (no test harness): the binary re-executes itself as the process that dies.

#[cfg(feature = "ipc")]
fn main() {
    use msgs::grid::TileId;
    use msgs::ipc::{Bus, Limits};
    use std::io::{BufRead, BufReader};
    use std::time::Duration;

    let topic = msgs::service::tile_progress(TileId { tx: 0, ty: 0 });
    if let Ok(run) = std::env::var("DEAD_CLEANUP_CHILD") {
        // The process that dies: a publisher and a subscriber, so that a connection exists.
        let bus = Bus::new_on(&run, "dead-cleanup-child", 0).unwrap().with_limits(Limits::for_run(1, 1, 1));
        let publisher = bus.publisher(&topic).unwrap();
        let _subscriber = bus.subscriber(&topic).unwrap();
        publisher.update_connections();
        println!("ready");
        std::thread::sleep(Duration::from_secs(60));
        return;
    }

    let run = format!("tdeadclean{}", std::process::id());
    let prefix = msgs::service::iox_prefix(&run);
    /// Kills the child and removes the run's files however the test ends.
    struct Guard(std::process::Child, String);
    impl Drop for Guard {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
            msgs::ipc::remove_run_files(&self.1);
        }
    }
    let mut g = Guard(
        std::process::Command::new(std::env::current_exe().unwrap())
            .env("DEAD_CLEANUP_CHILD", &run)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("the child"),
        run.clone(),
    );
    let child = &mut g.0;
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    {
        assert_eq!(line.trim(), "ready", "the child did not set up its ports");
        let connections = || -> Vec<String> {
            std::fs::read_dir("/dev/shm")
                .unwrap()
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix) && n.ends_with(".connection"))
                .collect()
        };
        let real = connections();
        assert_eq!(real.len(), 1, "one publisher, one subscriber: one connection, found {real:?}");
        // A second connection of the same sender, caught by the kill between shm_open and
        // ftruncate: <...>_<sender>_<receiver>.connection, empty and write-only.
        let stem = real[0].trim_end_matches(".connection");
        let (sender, _) = stem.rsplit_once('_').unwrap();
        let torn = format!("/dev/shm/{sender}_{}.connection", 1u128 << 100);
        {
            use std::os::unix::fs::OpenOptionsExt;
            std::fs::OpenOptions::new().write(true).create_new(true).mode(0o200).open(&torn).unwrap();
        }
        child.kill().unwrap();
        child.wait().unwrap();

        let cfg = msgs::ipc::run_config_on(&run, 0).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || tx.send(msgs::ipc::cleanup_dead_in(&cfg)));
        // a hang detector, not a speed bound: the cleanup takes milliseconds
        let removed = rx.recv_timeout(Duration::from_secs(60)).expect("the dead-node cleanup hangs on a zero-sized segment");
        assert_eq!(removed, 1, "the dead child's node");
        assert!(!std::path::Path::new(&torn).exists(), "the zero-sized connection {torn} is still there");
        assert!(connections().is_empty(), "connections left: {:?}", connections());
    }
    drop(g);
    println!("test a_dead_node_killed_while_creating_a_connection_is_cleaned_up ... ok");
}

#[cfg(not(feature = "ipc"))]
fn main() {}
