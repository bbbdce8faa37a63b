//! `mpirun -n 2 umwelt …` against one process: the same study and run outputs,
//! one error line for bad input, and a rank killed mid-study that ends the job
//! with rank 0's message and leaves a study that resumes without MPI. Built with
//! the `mpi` feature; each test says it is skipped when `mpirun` is absent.
//! Without the feature, one test: such a build refuses to be one of several ranks.

mod common;

#[test]
#[cfg(not(feature = "mpi"))]
fn a_build_without_mpi_refuses_to_be_one_of_several_ranks() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_umwelt"))
        .args(["run", "sim1", "--out", "/nonexistent/never-written"])
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("built without MPI: build it with --features mpi"),
        "{stderr}"
    );
}

#[cfg(feature = "mpi")]
mod ranks {
    use super::common::{deterministic_runs, ok, run_files, strs, tmp, tree, umwelt};

    use std::collections::BTreeMap;
    use std::path::Path;
    use std::process::{Child, Command, Output, Stdio};
    use std::time::{Duration, Instant};

    /// `mpirun -n 2` with the options its launcher needs here (Open MPI's, when it
    /// is Open MPI: as root, two ranks on any number of cores), or `None`, saying
    /// why the test is skipped.
    fn mpirun() -> Option<Command> {
        let version = match Command::new("mpirun").arg("--version").output() {
            Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).into_owned(),
            _ => {
                eprintln!(
                    "skipped: no mpirun on PATH (install Open MPI or MPICH to run this test)"
                );
                return None;
            }
        };
        let mut command = Command::new("mpirun");
        if version.contains("Open MPI") {
            command.args(["--allow-run-as-root", "--oversubscribe"]);
        }
        command.args(["-n", "2", env!("CARGO_BIN_EXE_umwelt")]);
        Some(command)
    }

    /// Runs `umwelt args` on two ranks.
    fn umwelt2(mut mpirun: Command, args: &[&str]) -> Output {
        mpirun.args(args).output().expect("mpirun runs")
    }

    /// The files of a study that do not measure the run: `summary.csv` and the figures.
    fn study_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
        let mut files = tree(&dir.join("figures"));
        files.insert(
            "summary.csv".into(),
            std::fs::read(dir.join("summary.csv")).unwrap(),
        );
        files
    }

    const STUDY: &[&str] = &[
        "study",
        "sim1",
        "--agents",
        "40",
        "--sweep",
        "scenes.p_env=0,0.05",
        "--set",
        "scenes.changes=60",
    ];

    #[test]
    fn a_study_on_two_ranks_writes_what_one_process_writes() {
        let Some(launcher) = mpirun() else { return };
        let (one, two) = (tmp("mpi-study-one"), tmp("mpi-study-two"));
        let args = |out: &Path, threads: &str| {
            let mut args = STUDY.to_vec();
            args.extend(["--threads", threads, "--out"]);
            args.push(out.to_str().unwrap());
            args.iter().map(ToString::to_string).collect::<Vec<_>>()
        };
        let a = args(&one, "2");
        ok(&umwelt(&strs(&a)));
        let b = args(&two, "1");
        let out = umwelt2(launcher, &strs(&b));
        ok(&out);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            stdout.contains("MPI: 2 ranks; rank 0 received"),
            "rank 0 reports the gather: {stdout}"
        );
        assert_eq!(
            stdout.matches("80 agents").count(),
            1,
            "one report, at rank 0: {stdout}"
        );
        assert_eq!(deterministic_runs(&one), deterministic_runs(&two));
        assert_eq!(study_files(&one), study_files(&two));
        // The blocks, which --resume and merge read, are those of one process too.
        let parts = |dir: &Path| tree(&dir.join("parts")).into_keys().collect::<Vec<_>>();
        assert_eq!(parts(&one), parts(&two));
        assert_eq!(parts(&two).len(), 5);

        // A study begun in one process resumes on two ranks.
        let three = tmp("mpi-study-three");
        super::common::copy_dir(&one, &three);
        for gone in [
            "runs.csv",
            "parts/block-000001.csv",
            "parts/block-000004.csv",
        ] {
            std::fs::remove_file(three.join(gone)).unwrap();
        }
        let mut c = args(&three, "1");
        c.push("--resume".into());
        let out = umwelt2(mpirun().unwrap(), &strs(&c));
        ok(&out);
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("(32 computed now)"),
            "the two missing blocks, and only they, are computed"
        );
        assert_eq!(deterministic_runs(&one), deterministic_runs(&three));
        assert_eq!(study_files(&one), study_files(&three));
    }

    #[test]
    fn runs_on_two_ranks_write_what_one_process_writes() {
        let Some(mpirun) = mpirun() else { return };
        let (one, two) = (tmp("mpi-run-one"), tmp("mpi-run-two"));
        // Two configs in one command: the ranks stay in step from run to run.
        let run = ["run", "sim1", "sim2", "--set", "scenes.changes=120"];
        let with = |out: &Path, threads: &'static str| {
            let mut args: Vec<&str> = run.to_vec();
            args.extend(["--threads", threads, "--out", out.to_str().unwrap()]);
            args.iter().map(ToString::to_string).collect::<Vec<_>>()
        };
        let a = with(&one, "2");
        ok(&umwelt(&strs(&a)));
        let b = with(&two, "1");
        let out = umwelt2(mpirun, &strs(&b));
        ok(&out);
        for name in ["sim1", "sim2"] {
            let (a, b) = (run_files(&one.join(name)), run_files(&two.join(name)));
            for key in ["C.npy", "counts.npy", "labels.npy", "summary.json"] {
                assert!(a.contains_key(key), "{name}/{key}");
            }
            assert_eq!(a, b, "{name}");
        }
    }

    #[test]
    fn bad_input_under_mpi_is_one_line_from_rank_0() {
        let Some(_) = mpirun() else { return };
        let dir = tmp("mpi-bad");
        let log = dir.join("x.mcap");
        let log = log.to_str().unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        let cases: [&[&str]; 3] = [
            &["study", "sim1", "--agents", "0"],
            &["run", "sim1", "--set", "scenes.p_env=2"],
            &["run", "sim1", "--record", log],
        ];
        for args in cases {
            let out = umwelt2(mpirun().unwrap(), args);
            assert!(!out.status.success(), "{args:?}");
            let stderr = String::from_utf8_lossy(&out.stderr);
            let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
            assert_eq!(errors.len(), 1, "{args:?}: {stderr}");
            if args.contains(&"--record") {
                assert!(errors[0].contains("--record under MPI"), "{stderr}");
            }
        }
        assert!(!Path::new(log).exists());
    }

    /// Waits for `child` for at most `limit`, killing it if it takes longer.
    fn wait_for(mut child: Child, limit: Duration) -> Output {
        let start = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > limit {
                child.kill().unwrap();
                panic!("the job hung: no end within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        child.wait_with_output().unwrap()
    }

    /// The process of rank `rank` among the children of the job marked `mark`
    /// (Open MPI and MPICH's Hydra name the rank in each rank's environment).
    fn rank_pid(mark: &str, rank: usize) -> Option<u32> {
        let wanted = [
            format!("UMWELT_TEST_JOB={mark}"),
            format!("OMPI_COMM_WORLD_RANK={rank}"),
        ];
        let hydra = format!("PMI_RANK={rank}");
        std::fs::read_dir("/proc")
            .ok()?
            .flatten()
            .find_map(|entry| {
                let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
                let environ = std::fs::read(entry.path().join("environ")).ok()?;
                let vars: Vec<String> = environ
                    .split(|&b| b == 0)
                    .map(|v| String::from_utf8_lossy(v).into_owned())
                    .collect();
                let rank_named = vars.contains(&wanted[1]) || vars.contains(&hydra);
                (vars.contains(&wanted[0]) && rank_named).then_some(pid)
            })
    }

    #[test]
    fn a_rank_killed_mid_study_ends_the_job_at_rank_0_and_the_study_resumes_without_mpi() {
        let Some(mut mpirun) = mpirun() else { return };
        let (killed, fresh) = (tmp("mpi-killed"), tmp("mpi-fresh"));
        let study = [
            "study",
            "sim2",
            "--agents",
            "480",
            "--set",
            "scenes.changes=100",
        ];
        let mark = format!("{}", std::process::id());
        let child = mpirun
            .args(study)
            .args(["--threads", "1", "--out", killed.to_str().unwrap()])
            .env("UMWELT_TEST_JOB", &mark)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Once rank 0 has written a block, rank 1 is killed.
        let start = Instant::now();
        while std::fs::read_dir(killed.join("parts")).map_or(true, |d| d.count() == 0) {
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "no block written"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        let pid = rank_pid(&mark, 1).expect("rank 1 is running");
        let kill = Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let out = wait_for(child, Duration::from_secs(120));
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("error: MPI: the job was ended before it finished")
                && stderr.contains("--resume"),
            "rank 0 says so: {stderr}"
        );
        assert!(!killed.join("runs.csv").exists(), "the study did not end");

        // Resumed in one process, it computes only the blocks that are missing,
        // and ends as a study run in one go.
        let mut resume: Vec<&str> = study.to_vec();
        resume.extend(["--resume", "--out", killed.to_str().unwrap()]);
        let out = umwelt(&resume);
        ok(&out);
        let stdout = String::from_utf8_lossy(&out.stdout);
        let computed: usize = stdout
            .split('(')
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{stdout}"));
        assert!(computed < 480, "{stdout}");
        let mut once: Vec<&str> = study.to_vec();
        once.extend(["--out", fresh.to_str().unwrap()]);
        ok(&umwelt(&once));
        assert_eq!(deterministic_runs(&killed), deterministic_runs(&fresh));
        assert_eq!(study_files(&killed), study_files(&fresh));
    }

    #[test]
    fn commands_that_share_no_work_run_once_at_rank_0() {
        let Some(launcher) = mpirun() else { return };
        let one = umwelt(&["presets"]);
        ok(&one);
        let two = umwelt2(launcher, &["presets"]);
        ok(&two);
        assert_eq!(one.stdout, two.stdout);
    }
}
