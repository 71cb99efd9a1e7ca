//! Safe wrapper over the SUNDIALS CVODE integrator.
//!
//! circuitc compiles a 0D cardiovascular circuit into a stiff ODE system `y' = f(t, y)` with an
//! exact Jacobian (see docs/design.md). This crate integrates such systems with CVODE's
//! variable-order BDF method, a Newton iteration and a dense direct linear solver fed by the
//! system's own Jacobian. It is the only crate in the workspace that contains `unsafe`; everything
//! above it codes against [`OdeSystem`] and [`Cvode`].
//!
//! Design points:
//! * One [`Cvode`] owns every SUNDIALS object it needs (context, integrator memory, state vector,
//!   dense matrix, linear solver) and frees them on drop. [`Cvode::reinit`] restarts it from a new
//!   state without reallocating, so a parameter sweep can reuse one instance per worker thread for
//!   thousands of samples ([`Cvode`] is `Send` when the system is).
//! * Systems of up to [`small_lu::MAX_SMALL_LU`] states factor CVODE's dense Newton matrix
//!   with a fixed-size LU ([`small_lu`]) plugged in through SUNDIALS' generic linear-solver
//!   interface; larger ones (or [`SolverOptions::small_lu`] = false) use SUNDIALS' dense solver.
//! * [`Cvode::advance_to`] never steps past the requested time (it sets CVODE's stop time), so
//!   cycle boundaries of a periodic simulation are hit exactly rather than interpolated.
//! * [`Cvode::step`] + [`Cvode::interpolate`] give dense output on a fine grid from CVODE's own
//!   interpolating polynomial, which is how metrics are sampled without shrinking the step.
//! * Failures never unwind into C: callbacks catch panics, and CVODE's own error text is captured
//!   (instead of being printed to stderr) and returned in a [`SolveError`]. CVODE's
//!   "t + h = t" warnings, which SUNDIALS would print to stdout, are switched off.
//!
//! ```
//! use circuitc_solve::{Cvode, OdeSystem, SolverOptions};
//!
//! /// y' = -k y
//! struct Decay(f64);
//!
//! impl OdeSystem for Decay {
//!     fn len(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
//!         ydot[0] = -self.0 * y[0];
//!         Ok(())
//!     }
//!     fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
//!         jac[0] = -self.0; // column-major n x n, zeroed before the call
//!         Ok(())
//!     }
//! }
//!
//! let mut cv = Cvode::new(Decay(2.0), 0.0, &[1.0], &SolverOptions::default())?;
//! cv.advance_to(1.0)?;
//! assert_eq!(cv.t(), 1.0);
//! assert!((cv.state()[0] - (-2.0f64).exp()).abs() < 1e-6);
//!
//! // Reuse the same allocations for another parameter value.
//! cv.system_mut().0 = 3.0;
//! cv.reinit(0.0, &[1.0])?;
//! cv.advance_to(1.0)?;
//! assert!((cv.state()[0] - (-3.0f64).exp()).abs() < 1e-6);
//! # Ok::<(), circuitc_solve::SolveError>(())
//! ```

#![warn(missing_docs)]

pub mod periodic;
pub mod small_lu;
pub use periodic::{run_periodic, sample_range, PeriodicError, PeriodicOptions, PeriodicRun};

use std::ffi::{c_char, c_int, c_long, c_void, CStr};
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::{self, NonNull};

use sundials_sys as sys;

/// The trait a system implements to be integrated; defined in `circuitc-ode` so that the
/// compiler can implement it without building SUNDIALS.
pub use circuitc_ode::OdeSystem;

/// Integrator settings. Tolerances are applied as CVODE's scalar relative/absolute pair.
#[derive(Clone, Debug)]
pub struct SolverOptions {
    /// Relative tolerance (default 1e-6).
    pub rtol: f64,
    /// Scalar absolute tolerance (default 1e-8).
    pub atol: f64,
    /// Maximum number of internal steps per call to [`Cvode::advance_to`] / [`Cvode::step`]
    /// (default 100 000).
    pub max_steps: i64,
    /// Maximum step size; 0 = unlimited.
    pub max_step: f64,
    /// Initial step size; 0 = CVODE estimates it.
    pub initial_step: f64,
    /// Maximum BDF order, 1..=5 (default 5).
    pub max_order: i32,
    /// Solve the Newton systems of up to [`small_lu::MAX_SMALL_LU`] states with a fixed-size
    /// LU ([`small_lu`]) instead of SUNDIALS' dense solver (default true).
    pub small_lu: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions { rtol: 1e-6, atol: 1e-8, max_steps: 100_000, max_step: 0.0, initial_step: 0.0, max_order: 5, small_lu: true }
    }
}

/// Integrator counters, accumulated over the lifetime of a [`Cvode`] (including across
/// [`Cvode::reinit`], which resets CVODE's own counters).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverStats {
    /// Internal steps taken.
    pub steps: u64,
    /// Calls to [`OdeSystem::rhs`] (including failed ones).
    pub rhs_evals: u64,
    /// Calls to [`OdeSystem::jacobian`] (including failed ones).
    pub jac_evals: u64,
    /// Linear solver setups (Newton matrix factorizations).
    pub linear_setups: u64,
    /// Local error test failures.
    pub error_test_failures: u64,
    /// Nonlinear (Newton) solver convergence failures.
    pub nonlinear_convergence_failures: u64,
}

impl std::ops::Add for SolverStats {
    type Output = SolverStats;
    fn add(self, o: SolverStats) -> SolverStats {
        SolverStats {
            steps: self.steps + o.steps,
            rhs_evals: self.rhs_evals + o.rhs_evals,
            jac_evals: self.jac_evals + o.jac_evals,
            linear_setups: self.linear_setups + o.linear_setups,
            error_test_failures: self.error_test_failures + o.error_test_failures,
            nonlinear_convergence_failures: self.nonlinear_convergence_failures + o.nonlinear_convergence_failures,
        }
    }
}

/// A failed CVODE call.
#[derive(Clone, Debug)]
pub struct SolveError {
    /// Integration time at which the failure happened (the last time reached).
    pub t: f64,
    /// CVODE (or CVLS) return flag, negative.
    pub code: i32,
    /// Symbolic name of `code`, e.g. `CV_CONV_FAILURE`.
    pub flag_name: String,
    /// CVODE's own error text, plus a panic message if a callback panicked.
    pub message: String,
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CVODE failed at t = {:.4} s: {}: {}", self.t, self.flag_name, self.message)
    }
}

impl std::error::Error for SolveError {}

/// Which family of return flags a SUNDIALS function uses (for naming the flag).
#[derive(Clone, Copy)]
enum Flags {
    Cvode,
    Linear,
}

/// State the RHS/Jacobian trampolines reach through CVODE's `user_data` pointer.
struct Callbacks<S> {
    system: S,
    n: usize,
    /// Switching functions CVODE was set up with (a swapped-in system must have as many).
    switches: usize,
    /// Where to report a caught panic (the `ErrorSink` owned by the same `Cvode`).
    sink: NonNull<ErrorSink>,
    /// Own call counters: CVODE's Jacobian counter lives in the linear solver interface and is
    /// only reset lazily (at the first step after `CVodeReInit`), so CVODE's numbers cannot be
    /// summed reliably across reinit. Counting the calls here is exact.
    rhs_calls: u64,
    jac_calls: u64,
}

/// Where the SUNDIALS error handler stores messages (reached through `err_user_data`) and the
/// callbacks store a caught panic. Only ever accessed through raw pointers, never borrowed
/// across calls, so `&self` methods may write to it (`Cvode` is not `Sync`).
#[derive(Default)]
struct ErrorSink {
    messages: Vec<String>,
    panic: Option<String>,
}

/// CVODE (BDF, Newton, dense direct solver) integrating one [`OdeSystem`].
pub struct Cvode<S: OdeSystem> {
    // Raw SUNDIALS handles; all owned, all freed in Drop (null = not yet created).
    ctx: sys::SUNContext,
    mem: *mut c_void,
    y: sys::N_Vector,
    /// Scratch output vector for `interpolate`.
    dky: sys::N_Vector,
    mat: sys::SUNMatrix,
    ls: sys::SUNLinearSolver,
    /// Heap allocations handed to C as user data (from `Box::into_raw`, freed in Drop).
    callbacks: NonNull<Callbacks<S>>,
    errors: NonNull<ErrorSink>,
    n: usize,
    /// CVODE's vector length: `n`, or 1 for a system without states (resistors and sources
    /// only), whose one placeholder entry stays 0 so that CVODE still drives time, output
    /// and switches.
    len: usize,
    t: f64,
    /// CVODE's integrator counters summed over all runs before the last reinit.
    base: SolverStats,
    /// Which switching functions fired at the last root return (CVodeGetRootInfo).
    fired: Vec<c_int>,
    /// A switch fired at `t` and is not yet applied: one-step mode returns first, so that
    /// the caller can still read dense output from the step that ended at the switch.
    pending_switch: bool,
    /// Integrator restarts at switches.
    switch_restarts: u64,
}

// SAFETY: a `Cvode` exclusively owns its SUNDIALS context and every object created in it, and the
// heap blocks behind its raw pointers; nothing is shared with another `Cvode` or kept in
// thread-local storage, and SUNDIALS serial objects have no thread affinity. Moving the whole
// bundle to another thread is therefore sound as long as the owned system `S` may move (`S: Send`).
// It is deliberately not `Sync`: `interpolate(&self)` writes into a scratch vector, and SUNDIALS
// objects must not be used from two threads at once.
unsafe impl<S: OdeSystem + Send> Send for Cvode<S> {}

impl<S: OdeSystem> Cvode<S> {
    /// BDF, Newton iteration, dense direct linear solver with the system's Jacobian.
    pub fn new(system: S, t0: f64, y0: &[f64], options: &SolverOptions) -> Result<Self, SolveError> {
        let n = system.len();
        let switches = system.switches();
        if y0.len() != n {
            return Err(ill_input(t0, format!("initial state has {} values, system has {} states (must be equal)", y0.len(), n)));
        }
        let len = n.max(1);
        let errors = into_raw(Box::<ErrorSink>::default());
        let callbacks = into_raw(Box::new(Callbacks { system, n, switches, sink: errors, rhs_calls: 0, jac_calls: 0 }));
        let mut cv = Cvode {
            ctx: ptr::null_mut(),
            mem: ptr::null_mut(),
            y: ptr::null_mut(),
            dky: ptr::null_mut(),
            mat: ptr::null_mut(),
            ls: ptr::null_mut(),
            callbacks,
            errors,
            n,
            len,
            t: t0,
            base: SolverStats::default(),
            fired: vec![0; switches],
            pending_switch: false,
            switch_restarts: 0,
        };
        // From here on, an early return drops `cv`, which frees whatever was created so far.
        let len = len as sys::sunindextype;
        // SAFETY: plain SUNDIALS construction calls; every returned pointer is checked before
        // use, `cv.errors`/`cv.callbacks` stay valid until after the context/memory are freed
        // (see Drop), and `y` has length `len` >= `n` so the copy stays in bounds.
        unsafe {
            if sys::SUNContext_Create(sys::comm_no_mpi(), &mut cv.ctx) != 0 || cv.ctx.is_null() {
                cv.ctx = ptr::null_mut();
                return Err(mem_fail(t0, "SUNContext_Create failed"));
            }
            // Replace the default handler (print to stderr) with one that records the message,
            // so it ends up in SolveError instead of on the terminal. SUNDIALS 7 has it on the
            // context; SUNDIALS 6 on the integrator (set below, once it exists).
            #[cfg(not(sundials6))]
            {
                sys::SUNContext_ClearErrHandlers(cv.ctx);
                sys::SUNContext_PushErrHandler(cv.ctx, Some(error_handler), cv.errors.as_ptr().cast::<c_void>());
            }

            cv.y = sys::N_VNew_Serial(len, cv.ctx);
            cv.dky = sys::N_VNew_Serial(len, cv.ctx);
            if cv.y.is_null() || cv.dky.is_null() {
                return Err(mem_fail(t0, "N_VNew_Serial failed"));
            }
            sys::N_VConst(0.0, cv.y);
            ptr::copy_nonoverlapping(y0.as_ptr(), sys::N_VGetArrayPointer(cv.y), n);

            cv.mem = sys::CVodeCreate(sys::CV_BDF, cv.ctx);
            if cv.mem.is_null() {
                return Err(cv.error_from(sys::CV_MEM_FAIL, Flags::Cvode, t0));
            }
            #[cfg(sundials6)]
            cv.check(sys::CVodeSetErrHandlerFn(cv.mem, Some(error_handler_v6), cv.errors.as_ptr().cast::<c_void>()), Flags::Cvode)?;
            cv.check(sys::CVodeInit(cv.mem, Some(rhs_trampoline::<S>), t0, cv.y), Flags::Cvode)?;
            cv.check(sys::CVodeSetUserData(cv.mem, cv.callbacks.as_ptr().cast::<c_void>()), Flags::Cvode)?;

            cv.mat = sys::SUNDenseMatrix(len, len, cv.ctx);
            if cv.mat.is_null() {
                return Err(mem_fail(t0, "SUNDenseMatrix failed"));
            }
            // Both factor the same dense matrix that CVODE forms as I - gamma J from our
            // Jacobian; only who factors it differs.
            match small_lu::new_small_lu(cv.len).filter(|_| options.small_lu) {
                Some(lu) => {
                    cv.ls = new_small_lu_solver(cv.ctx, lu);
                    if cv.ls.is_null() {
                        return Err(mem_fail(t0, "SUNLinSolNewEmpty failed"));
                    }
                }
                None => {
                    cv.ls = sys::SUNLinSol_Dense(cv.y, cv.mat, cv.ctx);
                    if cv.ls.is_null() {
                        return Err(mem_fail(t0, "SUNLinSol_Dense failed"));
                    }
                }
            }
            cv.check(sys::CVodeSetLinearSolver(cv.mem, cv.ls, cv.mat), Flags::Linear)?;
            cv.check(sys::CVodeSetJacFn(cv.mem, Some(jac_trampoline::<S>)), Flags::Linear)?;

            cv.check(sys::CVodeSetMaxOrd(cv.mem, options.max_order), Flags::Cvode)?;
            cv.check(sys::CVodeSetMaxNumSteps(cv.mem, options.max_steps as c_long), Flags::Cvode)?;
            cv.check(sys::CVodeSetMaxStep(cv.mem, options.max_step), Flags::Cvode)?;
            cv.check(sys::CVodeSetInitStep(cv.mem, options.initial_step), Flags::Cvode)?;
            // CVODE's only warning without root finding ("t + h = t on the next step") goes to
            // *stdout* through the SUNDIALS logger, where it would corrupt circuitc's CSV output;
            // a negative limit disables it. A step that really is too small still fails with an
            // error (and message) of its own.
            cv.check(sys::CVodeSetMaxHnilWarns(cv.mem, -1), Flags::Cvode)?;
            if switches > 0 {
                cv.check(sys::CVodeRootInit(cv.mem, switches as c_int, Some(switch_trampoline::<S>)), Flags::Cvode)?;
                // Switches fire only where their function falls through zero (OdeSystem's contract).
                let mut falling = vec![-1 as c_int; switches];
                cv.check(sys::CVodeSetRootDirection(cv.mem, falling.as_mut_ptr()), Flags::Cvode)?;
            }
        }
        cv.set_tolerances(options.rtol, options.atol)?;
        Ok(cv)
    }

    /// Restart from a new initial state (CVodeReInit), keeping all allocations. Used to reuse one instance across thousands of samples.
    pub fn reinit(&mut self, t0: f64, y0: &[f64]) -> Result<(), SolveError> {
        if y0.len() != self.n {
            return Err(ill_input(t0, format!("initial state has {} values, system has {} states", y0.len(), self.n)));
        }
        let mut y = y0.to_vec();
        if std::mem::take(&mut self.pending_switch) && t0 == self.t {
            // A switch fired right at the end of the last range: it still happened.
            let fired = self.fired.clone();
            self.system_mut().on_switch(t0, &mut y, &fired);
        }
        self.system_mut().on_restart(t0, &mut y);
        self.restart(t0, &y)
    }

    /// CVodeReInit at (t0, y0), without telling the system (`reinit` does).
    fn restart(&mut self, t0: f64, y0: &[f64]) -> Result<(), SolveError> {
        // CVodeReInit zeroes CVODE's integrator counters: bank them first.
        self.base = self.base + self.integrator_counters();
        // SAFETY: `y` has length `len` >= `n` = `y0.len()` (checked above; a placeholder entry stays
        // 0 from `new`) and is not borrowed (we hold `&mut self`).
        unsafe {
            ptr::copy_nonoverlapping(y0.as_ptr(), sys::N_VGetArrayPointer(self.y), self.n);
            self.check(sys::CVodeReInit(self.mem, t0, self.y), Flags::Cvode)?;
        }
        self.t = t0;
        Ok(())
    }

    /// Set the relative tolerance and one absolute tolerance per state (CVodeSVtolerances;
    /// takes effect at the next step).
    pub fn set_tolerances_per_state(&mut self, rtol: f64, atol: &[f64]) -> Result<(), SolveError> {
        if atol.len() != self.n {
            return Err(ill_input(self.t, format!("{} absolute tolerances for {} states", atol.len(), self.n)));
        }
        // SAFETY: `ctx` is valid; the vector has `n` entries (checked) and is destroyed after
        // CVODE has copied it (CVodeSVtolerances keeps its own clone).
        unsafe {
            let v = sys::N_VNew_Serial(self.len as _, self.ctx);
            if v.is_null() {
                return Err(mem_fail(self.t, "N_VNew_Serial failed"));
            }
            // The placeholder of a system without states (see `len`) takes any atol.
            sys::N_VConst(1.0, v);
            ptr::copy_nonoverlapping(atol.as_ptr(), sys::N_VGetArrayPointer(v), self.n);
            let ret = sys::CVodeSVtolerances(self.mem, rtol, v);
            sys::N_VDestroy(v);
            self.check(ret, Flags::Cvode)
        }
    }

    /// The last step's estimated local error of each state times its error weight
    /// (1 / (rtol |y| + atol)): the states whose accuracy limits the step size are near 1.
    pub fn weighted_local_errors(&self) -> Result<Vec<f64>, SolveError> {
        let mut out = vec![0.0; self.n];
        // SAFETY: `ctx` and `mem` are valid; both vectors have `n` entries and are destroyed
        // before returning.
        unsafe {
            let err = sys::N_VNew_Serial(self.len as _, self.ctx);
            let w = sys::N_VNew_Serial(self.len as _, self.ctx);
            if err.is_null() || w.is_null() {
                return Err(mem_fail(self.t, "N_VNew_Serial failed"));
            }
            let r1 = sys::CVodeGetEstLocalErrors(self.mem, err);
            let r2 = sys::CVodeGetErrWeights(self.mem, w);
            let (e, wv) = (sys::N_VGetArrayPointer(err), sys::N_VGetArrayPointer(w));
            for (i, o) in out.iter_mut().enumerate() {
                *o = (*e.add(i) * *wv.add(i)).abs();
            }
            sys::N_VDestroy(err);
            sys::N_VDestroy(w);
            self.check(r1, Flags::Cvode)?;
            self.check(r2, Flags::Cvode)?;
        }
        Ok(out)
    }

    /// Set the scalar relative and absolute tolerances (takes effect at the next step).
    pub fn set_tolerances(&mut self, rtol: f64, atol: f64) -> Result<(), SolveError> {
        // SAFETY: `mem` is a valid CVODE memory block for the lifetime of `self`.
        let ret = unsafe { sys::CVodeSStolerances(self.mem, rtol, atol) };
        self.check(ret, Flags::Cvode)
    }

    /// The system being integrated.
    pub fn system(&self) -> &S {
        // SAFETY: `callbacks` points to a live box owned by `self`; C only touches it during
        // solver calls, which need `&mut self`, so no mutable alias exists while this lives.
        unsafe { &(*self.callbacks.as_ptr()).system }
    }

    /// Mutable access to the system, e.g. to change parameters between runs (then [`reinit`](Self::reinit)).
    pub fn system_mut(&mut self) -> &mut S {
        // SAFETY: as in `system`; `&mut self` guarantees exclusivity.
        unsafe { &mut (*self.callbacks.as_ptr()).system }
    }

    /// Integrate to exactly tout (CVODE normal mode with tstop = tout so it never steps past tout). Returns after y(tout) is in state().
    ///
    /// `tout` must not lie behind [`t`](Self::t); `tout == t()` is a no-op.
    pub fn advance_to(&mut self, tout: f64) -> Result<(), SolveError> {
        // CVODE rejects a zero-length interval ("tout too close to t0"); `solve` returns at
        // once when the state is already y(tout).
        self.solve(tout, sys::CV_NORMAL).map(|_| ())
    }

    /// Take one internal step without passing tstop (CV_ONE_STEP with CVodeSetStopTime(tstop)); returns the time reached. Used for dense output on a fine grid between steps.
    ///
    /// Once `t() == tstop`, further calls return `tstop` without stepping.
    pub fn step(&mut self, tstop: f64) -> Result<f64, SolveError> {
        self.solve(tstop, sys::CV_ONE_STEP)
    }

    /// Interpolated solution at t within the last step (CVodeGetDky, k = 0), written into out.
    ///
    /// `t` must lie in `[t() - h_last, t()]`; `out.len()` must equal the system length.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SolveError> {
        if out.len() != self.n {
            return Err(ill_input(t, format!("output has {} values, system has {} states", out.len(), self.n)));
        }
        self.clear_messages();
        // SAFETY: `dky` is a scratch vector of length `n` owned by `self` that no Rust reference
        // points into; `Cvode` is not `Sync`, so no other thread can be in here concurrently.
        let ret = unsafe { sys::CVodeGetDky(self.mem, t, 0, self.dky) };
        self.check(ret, Flags::Cvode)?;
        // SAFETY: `dky` holds `n` values and `out` has length `n`.
        unsafe { ptr::copy_nonoverlapping(sys::N_VGetArrayPointer(self.dky), out.as_mut_ptr(), self.n) };
        Ok(())
    }

    /// Current integration time (the time `state()` belongs to).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state y(t()) (a view of CVODE's output vector).
    pub fn state(&self) -> &[f64] {
        // SAFETY: `y` holds `n` contiguous values and is only written during `&mut self` calls.
        unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(self.y), self.n) }
    }

    /// Counters accumulated over the lifetime of this instance.
    pub fn stats(&self) -> SolverStats {
        // SAFETY: read-only access to the callback counters; see `system`.
        let (rhs_calls, jac_calls) = unsafe {
            let cb = self.callbacks.as_ptr();
            ((*cb).rhs_calls, (*cb).jac_calls)
        };
        let own = SolverStats { rhs_evals: rhs_calls, jac_evals: jac_calls, ..SolverStats::default() };
        self.base + self.integrator_counters() + own
    }

    /// Number of state variables.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (a system without states is rejected by [`new`](Self::new)).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Size of the last internal step taken (0 before the first step).
    pub fn last_step(&self) -> f64 {
        let mut h = 0.0;
        // SAFETY: valid memory block and output pointer.
        unsafe { sys::CVodeGetLastStep(self.mem, &mut h) };
        h
    }

    /// The CVODE call shared by `advance_to` and `step`: stop at `tout` exactly. A switch
    /// (root) ends a one-step call early; in normal mode it is applied and integration goes on.
    fn solve(&mut self, tout: f64, itask: c_int) -> Result<f64, SolveError> {
        loop {
            self.apply_pending_switch()?;
            if self.t == tout {
                return Ok(self.t);
            }
            self.clear_messages();
            // SAFETY: `mem` and `y` are valid; the callbacks' user data is live, and `&mut self`
            // guarantees no Rust reference into the system or `y` exists during the call.
            let ret = unsafe {
                // The stop time is cleared by CVODE once reached, so set it on every call.
                self.check(sys::CVodeSetStopTime(self.mem, tout), Flags::Cvode)?;
                let mut tret = self.t;
                let ret = sys::CVode(self.mem, tout, self.y, &mut tret, itask);
                // On failure CVODE also returns the last time reached, with y at that time.
                self.t = tret;
                ret
            };
            self.check(ret, Flags::Cvode)?;
            if ret != sys::CV_ROOT_RETURN {
                return Ok(self.t);
            }
            // SAFETY: `fired` has one entry per switching function, as CVodeRootInit was told.
            let info = unsafe { sys::CVodeGetRootInfo(self.mem, self.fired.as_mut_ptr()) };
            self.check(info, Flags::Cvode)?;
            self.pending_switch = true;
            if itask == sys::CV_ONE_STEP {
                return Ok(self.t);
            }
        }
    }

    /// Let the system change mode at the switch found last, and restart CVODE there: the
    /// right-hand side changed discontinuously, so the BDF history is no longer valid.
    fn apply_pending_switch(&mut self) -> Result<(), SolveError> {
        if !std::mem::take(&mut self.pending_switch) {
            return Ok(());
        }
        let (t, mut y, fired) = (self.t, self.state().to_vec(), self.fired.clone());
        self.system_mut().on_switch(t, &mut y, &fired);
        self.switch_restarts += 1;
        self.restart(t, &y)
    }

    /// Restarts at switches so far (each one starts CVODE again at order 1).
    pub fn switch_restarts(&self) -> u64 {
        self.switch_restarts
    }

    /// CVODE's own counters since the last (re)initialisation.
    fn integrator_counters(&self) -> SolverStats {
        let get = |f: unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int| -> u64 {
            let mut v: c_long = 0;
            // SAFETY: `mem` is valid and `v` is a valid output location.
            unsafe { f(self.mem, &mut v) };
            v.max(0) as u64
        };
        SolverStats {
            steps: get(sys::CVodeGetNumSteps),
            linear_setups: get(sys::CVodeGetNumLinSolvSetups),
            error_test_failures: get(sys::CVodeGetNumErrTestFails),
            nonlinear_convergence_failures: get(sys::CVodeGetNumNonlinSolvConvFails),
            ..SolverStats::default()
        }
    }

    fn clear_messages(&self) {
        // SAFETY: the sink is owned by `self` and never borrowed across calls (see ErrorSink).
        unsafe {
            let sink = self.errors.as_ptr();
            (*sink).messages.clear();
            (*sink).panic = None;
        }
    }

    /// Turn a SUNDIALS return value into a Result (negative = failure).
    fn check(&self, ret: c_int, flags: Flags) -> Result<(), SolveError> {
        if ret < 0 {
            Err(self.error_from(ret, flags, self.t))
        } else {
            Ok(())
        }
    }

    /// Build a SolveError from a flag and whatever the error handler / callbacks recorded.
    fn error_from(&self, code: c_int, flags: Flags, t: f64) -> SolveError {
        // SAFETY: see `clear_messages`; we take the recorded messages out of the sinks.
        let (messages, panic) = unsafe {
            let sink = self.errors.as_ptr();
            (std::mem::take(&mut (*sink).messages), (*sink).panic.take())
        };
        // CVODE's messages are sentences; a failed step often reports two (cause, then outcome).
        let mut message = messages.join(" ");
        if let Some(p) = panic {
            if !message.is_empty() {
                message.push(' ');
            }
            message.push_str("Panic in callback: ");
            message.push_str(&p);
        }
        let flag_name = flag_name(code, flags);
        if message.is_empty() {
            message = format!("SUNDIALS returned {flag_name} ({code})");
        }
        SolveError { t, code, flag_name, message }
    }
}

impl<S: OdeSystem> Drop for Cvode<S> {
    fn drop(&mut self) {
        // SAFETY: each handle is either null or exclusively owned by `self`. Order matters: the
        // integrator first, then the objects it used, then the context they were created in,
        // and only then the user-data blocks the context/integrator pointed to.
        unsafe {
            if !self.mem.is_null() {
                sys::CVodeFree(&mut self.mem);
            }
            if !self.ls.is_null() {
                sys::SUNLinSolFree(self.ls);
            }
            if !self.mat.is_null() {
                sys::SUNMatDestroy(self.mat);
            }
            if !self.y.is_null() {
                sys::N_VDestroy(self.y);
            }
            if !self.dky.is_null() {
                sys::N_VDestroy(self.dky);
            }
            if !self.ctx.is_null() {
                sys::SUNContext_Free(&mut self.ctx);
            }
            drop(Box::from_raw(self.callbacks.as_ptr()));
            drop(Box::from_raw(self.errors.as_ptr()));
        }
    }
}

// ----- C callbacks -----------------------------------------------------------------------------

/// CVODE return values for callbacks: 0 ok, > 0 recoverable (retry smaller step), < 0 fatal.
const CB_OK: c_int = 0;
const CB_RECOVERABLE: c_int = 1;
const CB_FATAL: c_int = -1;

unsafe extern "C" fn rhs_trampoline<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    ydot: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: CVODE passes back the `Callbacks<S>` pointer set with CVodeSetUserData; it is live
    // and, during a solver call, referenced by nothing else. `y` and `ydot` are distinct serial
    // vectors of length `n`.
    let cb = unsafe { &mut *user_data.cast::<Callbacks<S>>() };
    cb.rhs_calls += 1;
    let n = cb.n;
    if n == 0 {
        // SAFETY: a system without states runs on one placeholder entry (`Cvode::len`).
        unsafe { *sys::N_VGetArrayPointer(ydot) = 0.0 };
    }
    let (y, ydot) = unsafe {
        (std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n), std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(ydot), n))
    };
    // Unwinding into C is undefined behaviour (or an abort): catch and report as fatal.
    match catch_unwind(AssertUnwindSafe(|| cb.system.rhs(t, y, ydot))) {
        // NaN/inf derivatives usually mean the step went somewhere unphysical: let CVODE retry.
        Ok(Ok(())) if ydot.iter().all(|v| v.is_finite()) => CB_OK,
        Ok(_) => CB_RECOVERABLE,
        Err(payload) => {
            // SAFETY: the sink outlives the callbacks block and is not borrowed elsewhere.
            unsafe { (*cb.sink.as_ptr()).panic = Some(panic_text(&*payload)) };
            CB_FATAL
        }
    }
}

unsafe extern "C" fn switch_trampoline<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    gout: *mut sys::sunrealtype,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: as in `rhs_trampoline`; `gout` has one entry per switching function.
    let cb = unsafe { &mut *user_data.cast::<Callbacks<S>>() };
    let n = cb.n;
    let y = unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n) };
    let m = cb.switches;
    if cb.system.switches() != m {
        // A system swapped in through `system_mut` with another switch count: CVODE's root
        // arrays have the old length.
        return CB_FATAL;
    }
    let g = unsafe { std::slice::from_raw_parts_mut(gout, m) };
    match catch_unwind(AssertUnwindSafe(|| cb.system.switch_values(t, y, g))) {
        Ok(Ok(())) if g.iter().all(|v| v.is_finite()) => CB_OK,
        Ok(_) => CB_FATAL,
        Err(payload) => {
            // SAFETY: the sink outlives the callbacks block and is not borrowed elsewhere.
            unsafe { (*cb.sink.as_ptr()).panic = Some(panic_text(&*payload)) };
            CB_FATAL
        }
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn jac_trampoline<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    _fy: sys::N_Vector,
    jac: sys::SUNMatrix,
    user_data: *mut c_void,
    _tmp1: sys::N_Vector,
    _tmp2: sys::N_Vector,
    _tmp3: sys::N_Vector,
) -> c_int {
    // SAFETY: as in `rhs_trampoline`; `jac` is our n x n dense matrix, whose data is one
    // contiguous column-major block of n*n values.
    let cb = unsafe { &mut *user_data.cast::<Callbacks<S>>() };
    cb.jac_calls += 1;
    let n = cb.n;
    if n == 0 {
        // SAFETY: the placeholder's 1 x 1 matrix (`Cvode::len`).
        unsafe { *sys::SUNDenseMatrix_Data(jac) = 0.0 };
    }
    let (y, jac) = unsafe {
        (std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n), std::slice::from_raw_parts_mut(sys::SUNDenseMatrix_Data(jac), n * n))
    };
    jac.fill(0.0);
    match catch_unwind(AssertUnwindSafe(|| cb.system.jacobian(t, y, jac))) {
        Ok(Ok(())) if jac.iter().all(|v| v.is_finite()) => CB_OK,
        Ok(_) => CB_RECOVERABLE,
        Err(payload) => {
            // SAFETY: the sink outlives the callbacks block and is not borrowed elsewhere.
            unsafe { (*cb.sink.as_ptr()).panic = Some(panic_text(&*payload)) };
            CB_FATAL
        }
    }
}

// ----- the fixed-size LU as a SUNDIALS linear solver -------------------------------------------

/// A SUNDIALS direct linear solver (SUNLinSolNewEmpty with our setup and solve) that factors
/// CVODE's dense Newton matrix with `lu`. Null if SUNDIALS could not allocate it.
///
/// # Safety
/// `ctx` must be a valid SUNDIALS context; the solver must be freed with SUNLinSolFree (which
/// calls `small_lu_free`) and used only with `n x n` dense matrices and serial vectors,
/// n = `lu.size()` (checked in setup and solve all the same).
unsafe fn new_small_lu_solver(ctx: sys::SUNContext, lu: Box<dyn small_lu::SmallLu>) -> sys::SUNLinearSolver {
    // SAFETY: see the function's contract; the ops block is the one SUNLinSolNewEmpty made.
    unsafe {
        let ls = sys::SUNLinSolNewEmpty(ctx);
        if ls.is_null() || (*ls).ops.is_null() {
            return ptr::null_mut();
        }
        let ops = (*ls).ops;
        (*ops).gettype = Some(small_lu_type);
        (*ops).getid = Some(small_lu_id);
        (*ops).setup = Some(small_lu_setup);
        (*ops).solve = Some(small_lu_solve);
        (*ops).free = Some(small_lu_free);
        // A thin pointer to the (fat) boxed trait object.
        (*ls).content = Box::into_raw(Box::new(lu)).cast::<c_void>();
        ls
    }
}

/// The `SmallLu` behind a solver made by `new_small_lu_solver`.
///
/// # Safety
/// `s` must come from `new_small_lu_solver` and not be freed; no other reference to its
/// content may be live.
unsafe fn small_lu_of<'a>(s: sys::SUNLinearSolver) -> Option<&'a mut Box<dyn small_lu::SmallLu>> {
    // SAFETY: per the contract the content is the box `new_small_lu_solver` leaked (or null).
    unsafe { (*s).content.cast::<Box<dyn small_lu::SmallLu>>().as_mut() }
}

unsafe extern "C" fn small_lu_type(_s: sys::SUNLinearSolver) -> sys::SUNLinearSolver_Type {
    sys::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

unsafe extern "C" fn small_lu_id(_s: sys::SUNLinearSolver) -> sys::SUNLinearSolver_ID {
    sys::SUNLinearSolver_ID_SUNLINEARSOLVER_CUSTOM
}

/// Factor the Newton matrix (CVODE calls this when it updates I - gamma J). A singular matrix
/// is recoverable, as with SUNDIALS' dense solver: CVODE retries with a smaller step.
unsafe extern "C" fn small_lu_setup(s: sys::SUNLinearSolver, a: sys::SUNMatrix) -> c_int {
    // SAFETY: CVODE passes the solver made by `new_small_lu_solver` and the dense matrix given
    // to CVodeSetLinearSolver, whose data is one column-major block of rows x columns values.
    unsafe {
        let Some(lu) = small_lu_of(s) else { return CB_FATAL };
        let n = lu.size();
        if a.is_null() || sys::SUNDenseMatrix_Rows(a) as usize != n || sys::SUNDenseMatrix_Columns(a) as usize != n {
            return CB_FATAL;
        }
        let data = std::slice::from_raw_parts(sys::SUNDenseMatrix_Data(a), n * n);
        match lu.factor(data) {
            Ok(()) => 0,
            Err(_) => sys::SUNLS_LUFACT_FAIL as c_int,
        }
    }
}

/// x = A^-1 b with the factors from the last setup.
unsafe extern "C" fn small_lu_solve(
    s: sys::SUNLinearSolver,
    _a: sys::SUNMatrix,
    x: sys::N_Vector,
    b: sys::N_Vector,
    _tol: sys::sunrealtype,
) -> c_int {
    // SAFETY: as in `small_lu_setup`; `x` and `b` are serial vectors of length n (checked),
    // possibly the same vector, so b is copied before x is borrowed.
    unsafe {
        let Some(lu) = small_lu_of(s) else { return CB_FATAL };
        let n = lu.size();
        if sys::N_VGetLength(x) as usize != n || sys::N_VGetLength(b) as usize != n {
            return CB_FATAL;
        }
        let (xp, bp) = (sys::N_VGetArrayPointer(x), sys::N_VGetArrayPointer(b));
        if xp != bp {
            ptr::copy_nonoverlapping(bp, xp, n);
        }
        lu.solve(std::slice::from_raw_parts_mut(xp, n));
        0
    }
}

/// SUNLinSolFree's op: drop the LU, then the object and its ops (SUNLinSolFreeEmpty).
unsafe extern "C" fn small_lu_free(s: sys::SUNLinearSolver) -> c_int {
    if s.is_null() {
        return 0;
    }
    // SAFETY: `s` came from `new_small_lu_solver`; its content is that function's box, taken
    // back exactly once here (the pointer is cleared).
    unsafe {
        let content = (*s).content.cast::<Box<dyn small_lu::SmallLu>>();
        if !content.is_null() {
            drop(Box::from_raw(content));
            (*s).content = ptr::null_mut();
        }
        sys::SUNLinSolFreeEmpty(s);
    }
    0
}

/// SUNDIALS 6's error handler (per integrator): record the message for the next SolveError.
#[cfg(sundials6)]
unsafe extern "C" fn error_handler_v6(
    _error_code: c_int,
    _module: *const c_char,
    _function: *const c_char,
    msg: *mut c_char,
    eh_data: *mut c_void,
) {
    if msg.is_null() || eh_data.is_null() {
        return;
    }
    // SAFETY: as in `error_handler`: `eh_data` is the registered `ErrorSink`, `msg` a
    // NUL-terminated string owned by SUNDIALS for the duration of the call.
    let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
        let text = CStr::from_ptr(msg).to_string_lossy().trim().to_owned();
        (*eh_data.cast::<ErrorSink>()).messages.push(text);
    }));
}

/// SUNDIALS error handler: record the message for the next SolveError.
#[cfg(not(sundials6))]
unsafe extern "C" fn error_handler(
    _line: c_int,
    _func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    _err_code: sys::SUNErrCode,
    err_user_data: *mut c_void,
    _sunctx: sys::SUNContext,
) {
    if msg.is_null() || err_user_data.is_null() {
        return;
    }
    // SAFETY: `err_user_data` is the `ErrorSink` registered in `new`, alive as long as the
    // context; `msg` is a NUL-terminated string owned by SUNDIALS for the duration of the call.
    let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
        let text = CStr::from_ptr(msg).to_string_lossy().trim().to_owned();
        (*err_user_data.cast::<ErrorSink>()).messages.push(text);
    }));
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_owned()
    }
}

// ----- flag names ------------------------------------------------------------------------------

extern "C" {
    // CVodeGet*ReturnFlagName return a malloc'd string that the caller must free.
    fn free(p: *mut c_void);
}

fn flag_name(code: c_int, flags: Flags) -> String {
    // SAFETY: the functions return a freshly malloc'd NUL-terminated string (or null on
    // allocation failure), which we copy and then free exactly once.
    unsafe {
        let p = match flags {
            Flags::Cvode => sys::CVodeGetReturnFlagName(code as c_long),
            Flags::Linear => sys::CVodeGetLinReturnFlagName(code as c_long),
        };
        if p.is_null() {
            return format!("flag {code}");
        }
        let name = CStr::from_ptr(p).to_string_lossy().into_owned();
        free(p.cast::<c_void>());
        name
    }
}

fn into_raw<T>(b: Box<T>) -> NonNull<T> {
    // Box::into_raw never returns null.
    NonNull::new(Box::into_raw(b)).expect("Box::into_raw returned null")
}

fn ill_input(t: f64, message: String) -> SolveError {
    SolveError { t, code: sys::CV_ILL_INPUT, flag_name: flag_name(sys::CV_ILL_INPUT, Flags::Cvode), message }
}

fn mem_fail(t: f64, message: &str) -> SolveError {
    SolveError { t, code: sys::CV_MEM_FAIL, flag_name: flag_name(sys::CV_MEM_FAIL, Flags::Cvode), message: message.to_owned() }
}
