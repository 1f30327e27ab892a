//! The C ABI called as C would (through the `extern "C"` functions): a whole closed-loop flight
//! allocates nothing after `ghv_guidance_init` / `ghv_sim_init` (a counting global allocator,
//! this binary's own), ends as `ghv simulate` does (the Rust driver of the same two calls) to
//! 1e-9, and every call refuses NULL, short and misaligned buffers, bad configurations and bad
//! navigation states with its status (the command stays valid).

use std::alloc::Layout;
use std::ffi::{c_void, CStr};
use std::mem::MaybeUninit;
use std::ptr::null_mut;

use ghv_ffi::ghv_status::*;
use ghv_ffi::*;

#[global_allocator]
static GLOBAL: ghv_testkit::CountingAlloc = ghv_testkit::CountingAlloc;

use ghv_testkit::counted;

/// Caller memory: `size` bytes at `align` (plus `offset`, to misalign on purpose).
struct Mem {
    p: *mut u8,
    layout: Layout,
}

impl Mem {
    fn new(size: usize, align: usize) -> Self {
        let layout = Layout::from_size_align(size + 64, align).expect("layout");
        // SAFETY: non-zero size.
        let p = unsafe { std::alloc::alloc_zeroed(layout) };
        assert!(!p.is_null());
        Self { p, layout }
    }
    fn at(&self, offset: usize) -> *mut c_void {
        // SAFETY: within the allocation (64 spare bytes).
        unsafe { self.p.add(offset) as *mut c_void }
    }
}

impl Drop for Mem {
    fn drop(&mut self) {
        // SAFETY: allocated with this layout.
        unsafe { std::alloc::dealloc(self.p, self.layout) }
    }
}

fn defaults() -> (ghv_config, ghv_truth_config) {
    let mut c = MaybeUninit::uninit();
    let mut t = MaybeUninit::uninit();
    // SAFETY: valid memory for both.
    unsafe {
        ghv_config_default(c.as_mut_ptr());
        ghv_truth_default(t.as_mut_ptr());
        (c.assume_init(), t.assume_init())
    }
}

fn name(s: ghv_status) -> String {
    // SAFETY: a static NUL-terminated string.
    unsafe { CStr::from_ptr(ghv_status_name(s)) }
        .to_string_lossy()
        .into_owned()
}

fn zero_nav() -> ghv_nav_state {
    ghv_nav_state {
        t_s: 0.0,
        r_eci_ft: [0.0; 3],
        v_eci_ft_s: [0.0; 3],
        weight_lb: 0.0,
    }
}

fn zero_cmd() -> ghv_command {
    ghv_command {
        alpha_deg: f64::NAN,
        bank_deg: f64::NAN,
        throttle: f64::NAN,
        eta: f64::NAN,
    }
}

#[test]
fn buffers_pointers_and_configs_are_checked() {
    let (cfg, truth) = defaults();
    assert_eq!(name(GHV_ERR_BUFFER), "GHV_ERR_BUFFER");
    let (gs, ga, ss, sa) = (
        ghv_guidance_size(),
        ghv_guidance_align(),
        ghv_sim_size(),
        ghv_sim_align(),
    );
    assert!(
        gs > 5_000_000 && ga >= 8 && ss > 1_000 && sa >= 8,
        "{gs} {ga} {ss} {sa}"
    );
    let gmem = Mem::new(gs, ga);
    let smem = Mem::new(ss, sa);
    let mut g: *mut ghv_guidance = null_mut();
    let mut s: *mut ghv_sim = null_mut();
    let mut nav = zero_nav();
    // SAFETY: every pointer is valid or NULL on purpose; the calls must refuse the bad ones.
    unsafe {
        assert_eq!(
            ghv_guidance_init(null_mut(), gs, &cfg, &mut g),
            GHV_ERR_NULL
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(0), gs - 1, &cfg, &mut g),
            GHV_ERR_BUFFER
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(4), gs, &cfg, &mut g),
            GHV_ERR_BUFFER
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(0), gs, std::ptr::null(), &mut g),
            GHV_ERR_NULL
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(0), gs, &cfg, null_mut()),
            GHV_ERR_NULL
        );
        let bad = ghv_config {
            target_speed_ft_s: f64::NAN,
            ..cfg
        };
        assert_eq!(
            ghv_guidance_init(gmem.at(0), gs, &bad, &mut g),
            GHV_ERR_CONFIG
        );
        assert!(g.is_null());
        // A guidance that failed to initialize is refused by every call.
        let mut info = MaybeUninit::<ghv_cycle_info>::uninit();
        let mut cmd = zero_cmd();
        let fake = gmem.at(0) as *mut ghv_guidance;
        assert_eq!(
            ghv_guidance_replan(fake, &nav, info.as_mut_ptr()),
            GHV_ERR_BUFFER
        );
        assert_eq!(ghv_guidance_command(fake, &nav, &mut cmd), GHV_ERR_BUFFER);
        assert_eq!(
            ghv_guidance_command(null_mut(), &nav, &mut cmd),
            GHV_ERR_NULL
        );
        // The sim.
        assert_eq!(
            ghv_sim_init(smem.at(0), ss - 8, &cfg, &truth, &mut s, &mut nav),
            GHV_ERR_BUFFER
        );
        assert_eq!(
            ghv_sim_init(smem.at(1), ss, &cfg, &truth, &mut s, &mut nav),
            GHV_ERR_BUFFER
        );
        let bad = ghv_truth_config {
            step_s: 0.0,
            ..truth
        };
        assert_eq!(
            ghv_sim_init(smem.at(0), ss, &cfg, &bad, &mut s, &mut nav),
            GHV_ERR_CONFIG
        );
        assert_eq!(
            ghv_sim_init(smem.at(0), ss, &cfg, &truth, &mut s, null_mut()),
            GHV_ERR_NULL
        );
        assert_eq!(
            ghv_sim_init(smem.at(0), ss, &cfg, &truth, &mut s, &mut nav),
            GHV_OK
        );
        let mut done = 0;
        let nan = zero_cmd();
        assert_eq!(ghv_sim_step(s, &nan, &mut nav, &mut done), GHV_ERR_STATE);
        assert_eq!(nav.t_s, 0.0, "a refused command does not step");
        assert_eq!(ghv_sim_step(s, &nan, &mut nav, null_mut()), GHV_ERR_NULL);
        assert_eq!(ghv_sim_set_time_limit(s, f64::NAN), GHV_ERR_CONFIG);
    }
}

#[test]
fn closed_loop_through_the_abi_allocates_nothing_and_matches_ghv_simulate() {
    let (cfg, truth) = defaults();
    let gmem = Mem::new(ghv_guidance_size(), ghv_guidance_align());
    let smem = Mem::new(ghv_sim_size(), ghv_sim_align());
    let mut g: *mut ghv_guidance = null_mut();
    let mut s: *mut ghv_sim = null_mut();
    let mut nav = zero_nav();
    // SAFETY: valid memory and pointers throughout.
    unsafe {
        assert_eq!(
            ghv_sim_init(smem.at(0), ghv_sim_size(), &cfg, &truth, &mut s, &mut nav),
            GHV_OK
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(0), ghv_guidance_size(), &cfg, &mut g),
            GHV_OK
        );
    }
    let ((steps, replans, faults), allocs) = counted(|| {
        let (mut steps, mut replans, mut faults) = (0usize, 0usize, 0usize);
        let mut info = MaybeUninit::<ghv_cycle_info>::uninit();
        let mut cmd = zero_cmd();
        let mut done = 0;
        // SAFETY: valid pointers throughout.
        unsafe {
            while done == 0 && steps < 100_000 {
                if steps == 1_000 {
                    // A kilometre jump and a NaN: GHV_ERR_STATE, and still a valid command.
                    let mut bad = nav;
                    bad.r_eci_ft[2] += 4_000.0;
                    assert_eq!(
                        ghv_guidance_replan(g, &bad, info.as_mut_ptr()),
                        GHV_ERR_STATE
                    );
                    assert_eq!(ghv_guidance_command(g, &bad, &mut cmd), GHV_ERR_STATE);
                    assert!(cmd.alpha_deg.is_finite() && cmd.throttle.is_finite());
                    bad.v_eci_ft_s[0] = f64::NAN;
                    assert_eq!(ghv_guidance_command(g, &bad, &mut cmd), GHV_ERR_STATE);
                    assert!(cmd.alpha_deg.is_finite() && cmd.bank_deg.is_finite());
                    faults += 3;
                }
                assert_eq!(ghv_guidance_replan(g, &nav, info.as_mut_ptr()), GHV_OK);
                let i = info.assume_init();
                replans += i.replanned as usize;
                assert_eq!(ghv_guidance_command(g, &nav, &mut cmd), GHV_OK);
                assert_eq!(
                    ghv_sim_set_time_limit(s, i.plan_final_time_s + GHV_MAX_OVERRUN_S),
                    GHV_OK
                );
                assert_eq!(ghv_sim_step(s, &cmd, &mut nav, &mut done), GHV_OK);
                steps += 1;
            }
        }
        (steps, replans, faults)
    });
    eprintln!(
        "[ffi] {steps} steps, {replans} re-plans, {faults} refused states: t {:.6} s, \
         W {:.6} lb; {allocs} allocations",
        nav.t_s, nav.weight_lb
    );
    assert_eq!(allocs, 0, "allocations after init through the C ABI");
    // The same flight through the std driver (`ghv simulate` on the default scenario).
    let sim = ::ghv_guidance::sim::simulate(
        &::ghv_guidance::Scenario::default(),
        &::ghv_guidance::sim::SimOptions::default(),
    )
    .expect("ghv simulate");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(nav.weight_lb, sim.final_weight_lb) <= 1e-9,
        "{} vs {}",
        nav.weight_lb,
        sim.final_weight_lb
    );
    assert!(
        rel(nav.t_s, sim.final_time_s) <= 1e-9,
        "{} vs {}",
        nav.t_s,
        sim.final_time_s
    );
    assert!(sim.targets_met);
}

/// `max_bank_deg` through the C config: refused outside (0, 180], and a 30 deg limit on the
/// nominal case (whose optimum banks to 54 deg) flies closed loop with every command within
/// it, ending as `ghv simulate` with `[constraints] max_bank_deg = 30` (the Rust driver, its
/// own configuration path) to 1e-9.
#[test]
#[ignore = "a bank-limited cold plan and two flights (~40 s in release)"]
fn bank_limit_through_the_abi_matches_ghv_simulate() {
    let (cfg, truth) = defaults();
    assert_eq!(cfg.max_bank_deg, 180.0, "the default is no limit");
    let gmem = Mem::new(ghv_guidance_size(), ghv_guidance_align());
    let smem = Mem::new(ghv_sim_size(), ghv_sim_align());
    let mut g: *mut ghv_guidance = null_mut();
    let mut s: *mut ghv_sim = null_mut();
    let mut nav = zero_nav();
    for bad in [0.0, -30.0, 180.5, f64::NAN] {
        let c = ghv_config {
            max_bank_deg: bad,
            ..cfg
        };
        // SAFETY: valid memory and pointers.
        let st = unsafe { ghv_guidance_init(gmem.at(0), ghv_guidance_size(), &c, &mut g) };
        assert_eq!(st, GHV_ERR_CONFIG, "max_bank_deg {bad}");
    }
    let limited = ghv_config {
        max_bank_deg: 30.0,
        ..cfg
    };
    let mut max_bank = 0.0f64;
    // SAFETY: valid memory and pointers throughout.
    unsafe {
        assert_eq!(
            ghv_sim_init(
                smem.at(0),
                ghv_sim_size(),
                &limited,
                &truth,
                &mut s,
                &mut nav
            ),
            GHV_OK
        );
        assert_eq!(
            ghv_guidance_init(gmem.at(0), ghv_guidance_size(), &limited, &mut g),
            GHV_OK
        );
        let mut info = MaybeUninit::<ghv_cycle_info>::uninit();
        let mut cmd = zero_cmd();
        let mut done = 0;
        let mut steps = 0usize;
        while done == 0 && steps < 100_000 {
            assert_eq!(ghv_guidance_replan(g, &nav, info.as_mut_ptr()), GHV_OK);
            let i = info.assume_init();
            assert_eq!(ghv_guidance_command(g, &nav, &mut cmd), GHV_OK);
            max_bank = max_bank.max(cmd.bank_deg.abs());
            assert_eq!(
                ghv_sim_set_time_limit(s, i.plan_final_time_s + GHV_MAX_OVERRUN_S),
                GHV_OK
            );
            assert_eq!(ghv_sim_step(s, &cmd, &mut nav, &mut done), GHV_OK);
            steps += 1;
        }
    }
    eprintln!(
        "[ffi] bank <= 30 deg: t {:.6} s, W {:.6} lb, max |bank| {max_bank:.6} deg",
        nav.t_s, nav.weight_lb
    );
    assert!(max_bank <= 30.0 + 1e-9, "max |bank| {max_bank}");
    let mut sc = ::ghv_guidance::Scenario::default();
    sc.constraints.max_bank_deg = Some(30.0);
    let sim = ::ghv_guidance::sim::simulate(&sc, &::ghv_guidance::sim::SimOptions::default())
        .expect("ghv simulate");
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(nav.weight_lb, sim.final_weight_lb) <= 1e-9 && rel(nav.t_s, sim.final_time_s) <= 1e-9,
        "C {} lb at {} s vs ghv simulate {} lb at {} s",
        nav.weight_lb,
        nav.t_s,
        sim.final_weight_lb,
        sim.final_time_s
    );
    assert!(sim.targets_met);
}
