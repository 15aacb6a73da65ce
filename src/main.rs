//! The `graspbench` binary: parse the command line, run it, map the outcome to an exit code.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = graspbench::cli::Cli::parse();
    // `train grounding --threads N` and `eval grounding --threads N` size candle's pools (candle 0.11
    // reads CANDLE_NUM_THREADS for its elementwise barrier pool and RAYON_NUM_THREADS for
    // matmuls, once, at first use). On the shared 2-core machine one thread trained 2-3 times
    // faster than two: the pool's main thread spins on workers that other processes have
    // descheduled.
    let threads = match &cli.command {
        graspbench::cli::Command::Train(graspbench::cli::TrainArgs {
            kind: graspbench::cli::TrainKind::Grounding(args),
        }) => Some(args.threads),
        graspbench::cli::Command::Eval(graspbench::cli::EvalArgs {
            kind: graspbench::cli::EvalKind::Grounding(args),
        }) => Some(args.threads),
        _ => None,
    };
    // SAFETY (both blocks): the process is still single-threaded here.
    if let Some(n) = threads {
        let n = n.to_string();
        unsafe {
            std::env::set_var("CANDLE_NUM_THREADS", &n);
            std::env::set_var("RAYON_NUM_THREADS", &n);
        }
    }
    // Trials run in parallel over `--jobs` (rayon's pool, sized from RAYON_NUM_THREADS by
    // default); the grounding model inside each uses no barrier-pool workers (with two, the
    // grounding stage of a 120-trial run took 119 ms a frame, median; `eval grounding` on one
    // thread, 17 ms).
    // `bench grounding` and `bench trial` time the model as `run` runs it.
    let as_in_run = match &cli.command {
        graspbench::cli::Command::Run(_) => true,
        graspbench::cli::Command::Bench(b) => {
            matches!(b.target, graspbench::cli::BenchTarget::Grounding | graspbench::cli::BenchTarget::Trial)
        }
        _ => false,
    };
    if as_in_run && std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        unsafe { std::env::set_var("CANDLE_NUM_THREADS", "1") };
    }
    // candle sizes its matmul thread pool from RAYON_NUM_THREADS, else from a physical-core
    // count that can exceed the CPUs this process may use (oversubscribed, a training step
    // took 2-5 times as long on the 2-core machine). Set before any thread starts.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let n = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
        // SAFETY: the process is still single-threaded here.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", n.to_string()) };
    }
    graspbench::cli::run(cli)
}
