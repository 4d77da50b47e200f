//! `vibrosync::interrupt`: what an interruption cleans up. In a test binary of its own, with a
//! single test: the registry is process-wide, and an interruption is for good.

use std::time::Duration;
use vibrosync::interrupt::{critical, interrupt, interrupted, register, unregister, written};
use vibrosync::interrupt::{Left, Pending};

#[test]
fn an_interruption_removes_the_registered_temporaries_and_releases_the_locks() {
    let d = std::env::temp_dir().join(format!("vibrosync-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join(".run.tmp-1/sub")).unwrap();
    std::fs::write(d.join(".run.tmp-1/sub/a.csv"), "half").unwrap();
    std::fs::create_dir_all(d.join("sweep")).unwrap();
    std::fs::write(d.join("sweep/sweep.lock"), "12345\n").unwrap();
    std::fs::write(d.join("sweep/points.jsonl"), "{}\n{}\n{\"cut").unwrap();
    let _run = critical(|| {
        register(Pending::RunFolder {
            target: d.join("run"),
            temp: d.join(".run.tmp-1"),
            previous: true,
        })
    });
    let _sweep = critical(|| {
        register(Pending::Sweep {
            dir: d.join("sweep"),
            lock: d.join("sweep/sweep.lock"),
            journal: "points.jsonl".into(),
        })
    });
    // A registration that ended is not cleaned up; sections nest within a thread.
    std::fs::create_dir_all(d.join("kept")).unwrap();
    let other = register(Pending::RunFolder {
        target: d.join("kept-target"),
        temp: d.join("kept"),
        previous: false,
    });
    critical(|| critical(|| unregister(other)));
    written(&d.join("out.json"));
    // A file inside a registered temporary is part of that run, not an output of its own.
    written(&d.join(".run.tmp-1/sub/a.csv"));

    // A critical section in progress (an exchange of folders) finishes before the cleanup.
    let (started_tx, started_rx) = std::sync::mpsc::channel();
    let d2 = d.clone();
    let busy = std::thread::spawn(move || {
        critical(|| {
            started_tx.send(()).unwrap();
            std::thread::sleep(Duration::from_millis(300));
            std::fs::write(d2.join("finished-swap"), "complete").unwrap();
        })
    });
    started_rx.recv().unwrap();
    assert!(!interrupted());
    let left = interrupt();
    assert!(interrupted());
    assert!(
        d.join("finished-swap").exists(),
        "the cleanup waited for the critical section"
    );
    busy.join().unwrap();
    assert_eq!(
        left,
        vec![
            Left::RunFolder {
                target: d.join("run"),
                previous: true
            },
            Left::Sweep {
                dir: d.join("sweep"),
                finished: 2
            },
            Left::Written {
                target: d.join("out.json")
            },
        ]
    );
    assert!(!d.join(".run.tmp-1").exists());
    assert!(d.join("kept").exists());
    assert_eq!(std::fs::read(d.join("sweep/sweep.lock")).unwrap(), b"");
    assert_eq!(
        std::fs::read_to_string(d.join("sweep/points.jsonl")).unwrap(),
        "{}\n{}\n{\"cut"
    );
    // Once interrupted, a critical section never starts.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        critical(|| ());
        let _ = tx.send(());
    });
    assert!(rx.recv_timeout(Duration::from_millis(300)).is_err());
    assert!(interrupt().is_empty());
    let _ = std::fs::remove_dir_all(&d);
}
