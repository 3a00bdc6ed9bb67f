//! The decomposed time loop: one backend per slab, the same stages and the
//! same observer contract as [`Simulation::run`], with the halo exchange,
//! the global time step, migration and re-balancing between them.
//!
//! This is the host-staged path: every step each slab's particles go to its
//! backend through `Backend::upload` and come back through
//! `Backend::download`. It runs on any backend and is what the CPU tests
//! check; on GPUs it moves every particle over PCIe twice a step, which the
//! device-resident path (see the module README) removes.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::halo::{self, SlabExtent};
use super::partition::{Partition, XHistogram};
use super::rows;
use crate::backend::{Backend, InflowInsert, UsReport};
use crate::config::SimConfig;
use crate::diagnostics::{Diagnostics, StepDiagnostics};
use crate::error::{BlowUpSite, SolverError, require_positive};
use crate::observer::{Control, Observer, Snapshot};
use crate::sim::{RunSummary, Simulation, StageTimings, StepTally};
use crate::state::{DEAD, State};

/// Where the slab boundaries start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum InitialPartition {
    /// Equal particle counts (histogram prefix).
    Balanced,
    /// Equal widths over the domain's x extent (re-balancing fixes it).
    Uniform,
    /// These N − 1 interior bounds (e.g. those a previous run ended with).
    Given(Vec<f32>),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecompParams {
    /// Check the balance every this many steps (0: never re-balance).
    pub rebalance_every: u64,
    /// Re-balance when max_k n_k / mean − 1 exceeds this.
    pub rebalance_threshold: f64,
    /// Bins of the x histogram the boundaries are placed on.
    pub histogram_bins: usize,
    pub initial: InitialPartition,
    /// Halo depth in kernel supports; None: from the stage contracts
    /// (`halo::depth_supports`). Only tests should set it.
    pub halo_supports: Option<u32>,
}

impl Default for DecompParams {
    fn default() -> Self {
        DecompParams {
            rebalance_every: 20,
            rebalance_threshold: 0.05,
            histogram_bins: 1 << 16,
            initial: InitialPartition::Balanced,
            halo_supports: None,
        }
    }
}

impl DecompParams {
    pub fn validate(&self) -> Result<(), SolverError> {
        if !(self.rebalance_threshold.is_finite() && self.rebalance_threshold >= 0.0) {
            return Err(SolverError::invalid(
                "rebalance_threshold",
                format!("must be a number >= 0, got {}", self.rebalance_threshold),
            ));
        }
        if self.histogram_bins == 0 || self.histogram_bins > 1 << 24 {
            return Err(SolverError::invalid(
                "histogram_bins",
                format!("{} is outside 1–2^24", self.histogram_bins),
            ));
        }
        if let InitialPartition::Given(b) = &self.initial
            && !(b.iter().all(|x| x.is_finite()) && b.windows(2).all(|w| w[0] <= w[1]))
        {
            return Err(SolverError::invalid(
                "initial",
                "given bounds must be finite and non-decreasing",
            ));
        }
        if self.halo_supports == Some(0) {
            return Err(SolverError::invalid("halo_supports", "must be at least 1"));
        }
        Ok(())
    }
}

/// What a decomposed run adds to the plain summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecompSummary {
    pub run: RunSummary,
    pub slabs: usize,
    pub halo_supports: u32,
    /// Halo width of the last step, m.
    pub halo_width_m: f32,
    /// Mean number of ghost copies per step, all slabs together.
    pub ghosts_per_step: f64,
    /// Particles that changed slab (boundary crossings and re-balancing).
    pub migrated: u64,
    pub rebalances: u64,
    /// Largest imbalance seen at a balance check (before re-balancing).
    pub max_imbalance: f64,
    pub final_bounds: Vec<f32>,
    /// Live particles per slab at the end.
    pub final_counts: Vec<u64>,
    /// True if every ghost came from an adjacent slab (what a
    /// neighbour-to-neighbour device exchange needs).
    pub neighbour_only: bool,
    /// Host seconds spent building halos, migrating and gathering.
    pub exchange_s: f64,
}

/// The particles of a run split into slabs, plus the dead ones, which
/// belong to no slab: they are free slots that BC turns into inflow
/// particles wherever the inflow is due.
struct Slabs {
    part: Partition,
    owned: Vec<State>,
    pool: State,
    x_min: f32,
    x_max: f32,
    period: Option<f32>,
}

impl Slabs {
    fn extent(&self, k: usize) -> SlabExtent {
        let n = self.part.slabs();
        let (mut lo, mut hi) = self.part.interval(k, self.x_min, self.x_max);
        if self.period.is_none() {
            // The outer slabs own everything beyond the box as well.
            if k == 0 {
                lo = f32::NEG_INFINITY;
            }
            if k + 1 == n {
                hi = f32::INFINITY;
            }
        }
        SlabExtent {
            lo,
            hi,
            period: self.period,
        }
    }

    fn live_counts(&self) -> Vec<u64> {
        self.owned.iter().map(|s| s.len() as u64).collect()
    }

    /// Moves every particle to the slab that owns its x and every dead one
    /// to the pool; returns how many changed place.
    fn migrate(&mut self) -> u64 {
        let n = self.part.slabs();
        let mut keep: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut moving: Vec<State> = vec![State::default(); n];
        let mut moved = 0u64;
        let mut dead = State::default();
        for (k, s) in self.owned.iter().enumerate() {
            for i in 0..s.len() {
                if s.kind[i] == DEAD {
                    rows::append_one(&mut dead, s, i);
                    continue;
                }
                let to = self.part.owner(s.pos[i][0]);
                if to == k {
                    keep[k].push(i as u32);
                } else {
                    rows::append_one(&mut moving[to], s, i);
                    moved += 1;
                }
            }
        }
        for ((owned, keep), moving) in self.owned.iter_mut().zip(&keep).zip(&moving) {
            if keep.len() != owned.len() {
                *owned = rows::select(owned, keep);
            }
            rows::append(owned, moving);
        }
        if !dead.is_empty() {
            rows::append(&mut self.pool, &dead);
            self.pool = rows::gather_by_id([&self.pool]);
        }
        moved
    }

    /// Takes the `n` lowest-id dead particles out of the pool.
    fn take_dead(&mut self, n: usize) -> State {
        let n = n.min(self.pool.len());
        let taken: Vec<u32> = (0..n as u32).collect();
        let rest: Vec<u32> = (n as u32..self.pool.len() as u32).collect();
        let out = rows::select(&self.pool, &taken);
        self.pool = rows::select(&self.pool, &rest);
        out
    }

    fn histogram(&self, bins: usize) -> Result<XHistogram, SolverError> {
        let mut total = XHistogram::new(self.x_min, self.x_max, bins)?;
        for s in &self.owned {
            // One histogram per slab, then the sum: the device form.
            let mut h = XHistogram::new(self.x_min, self.x_max, bins)?;
            for p in &s.pos {
                h.add(p[0]);
            }
            total.merge(&h)?;
        }
        Ok(total)
    }

    fn gather(&self) -> State {
        rows::gather_by_id(self.owned.iter().chain(std::iter::once(&self.pool)))
    }
}

/// Checks that ids are exactly 0..n, so an id indexes per-particle tables
/// and the id-ordered gathered state has index == id.
fn check_ids(s: &State) -> Result<(), SolverError> {
    let n = s.len();
    let mut seen = vec![false; n];
    for &id in &s.id {
        let k = id as usize;
        if k >= n || seen[k] {
            return Err(SolverError::State(format!(
                "particle ids must be 0..{n} without repeats to decompose (id {id})"
            )));
        }
        seen[k] = true;
    }
    Ok(())
}

fn add_diag(a: &mut Diagnostics, b: &Diagnostics) {
    a.mass += b.mass;
    a.gas_mass += b.gas_mass;
    for c in 0..3 {
        a.momentum[c] += b.momentum[c];
    }
    a.kinetic_energy += b.kinetic_energy;
    a.internal_energy += b.internal_energy;
    a.potential_energy += b.potential_energy;
    a.total_energy += b.total_energy;
    a.max_mach = a.max_mach.max(b.max_mach);
    let c = &mut a.counts;
    c.gas += b.counts.gas;
    c.fixed += b.counts.fixed;
    c.inflow += b.counts.inflow;
    c.outflow += b.counts.outflow;
    c.dead += b.counts.dead;
}

fn site(s: &State, step: u64, time: f64, index: usize) -> BlowUpSite {
    BlowUpSite {
        step,
        time,
        // Indices refer to the gathered, id-ordered state (index == id).
        index: s.id.get(index).map_or(usize::MAX, |&id| id as usize),
        id: s.id.get(index).copied().unwrap_or(u32::MAX),
        position: s.pos.get(index).copied().unwrap_or([f32::NAN; 3]),
    }
}

/// The exchange's bookkeeping over a run, for the summary.
struct Exchange {
    /// Host seconds spent building halos, migrating and gathering.
    seconds: f64,
    /// Ghost copies, all steps and slabs together.
    ghosts: u64,
    migrated: u64,
    rebalances: u64,
    /// Steps since the last balance check.
    since_check: u64,
    max_imbalance: f64,
    neighbour_only: bool,
    /// Halo width of the last step, m.
    width: f32,
}

impl Exchange {
    fn new(seconds: f64) -> Exchange {
        Exchange {
            seconds,
            ghosts: 0,
            migrated: 0,
            rebalances: 0,
            since_check: 0,
            max_imbalance: 0.0,
            neighbour_only: true,
            width: 0.0,
        }
    }

    /// The summary of a run whose loop `run` summarised.
    fn summary(self, run: RunSummary, slabs: &Slabs, depth: u32) -> DecompSummary {
        let steps = run.steps;
        DecompSummary {
            run,
            slabs: slabs.owned.len(),
            halo_supports: depth,
            halo_width_m: self.width,
            ghosts_per_step: if steps > 0 {
                self.ghosts as f64 / steps as f64
            } else {
                0.0
            },
            migrated: self.migrated,
            rebalances: self.rebalances,
            max_imbalance: self.max_imbalance,
            final_bounds: slabs.part.bounds.clone(),
            final_counts: slabs.live_counts(),
            neighbour_only: self.neighbour_only,
            exchange_s: self.seconds,
        }
    }
}

/// BC plan: the inflow due now, each insert for the slab that owns its x.
fn plan_inserts(
    sim: &mut Simulation,
    part: &Partition,
    dead_available: usize,
) -> (Vec<Vec<InflowInsert>>, f32) {
    let inserts = match &mut sim.inflow {
        Some(book) => book.due(dead_available),
        None => Vec::new(),
    };
    let mut slab_inserts: Vec<Vec<InflowInsert>> = vec![Vec::new(); part.slabs()];
    for q in &inserts {
        slab_inserts[part.owner(q.pos[0])].push(*q);
    }
    let h = inserts.iter().fold(0.0f32, |m, q| m.max(q.h));
    (slab_inserts, h)
}

/// Checks the arguments of [`run`].
fn validate(
    sim: &Simulation,
    nslabs: usize,
    params: &DecompParams,
    t_end: f64,
) -> Result<(), SolverError> {
    params.validate()?;
    require_positive("t_end", t_end)?;
    // The slab driver has no sink stage nor fans yet: refuse, not ignore.
    if !sim.devices.devices.is_empty() {
        return Err(SolverError::invalid(
            "devices",
            "ventilation devices run on one slab only (Simulation::run)",
        ));
    }
    if let Some(iv) = sim.snapshot_interval {
        require_positive("snapshot_interval", iv)?;
    }
    if t_end <= sim.time {
        return Err(SolverError::invalid(
            "t_end",
            format!("{t_end} s is not after the current time {} s", sim.time),
        ));
    }
    if nslabs == 0 {
        return Err(SolverError::invalid("backends", "at least one is needed"));
    }
    sim.config.validate()?;
    sim.state.validate()?;
    check_ids(&sim.state)
}

/// The particles of `sim` split into `nslabs` slabs as `initial` says.
fn initial_slabs(
    sim: &Simulation,
    nslabs: usize,
    params: &DecompParams,
) -> Result<Slabs, SolverError> {
    let dom = sim.config.domain;
    let (x_min, x_max) = (dom.min[0], dom.max[0]);
    let mut slabs = Slabs {
        part: Partition::uniform(nslabs, x_min, x_max)?,
        owned: vec![State::default(); nslabs],
        pool: State::default(),
        x_min,
        x_max,
        period: dom.periodic[0].then(|| dom.length(0)),
    };
    // Everything starts in slab 0, then moves to its owner.
    slabs.owned[0] = sim.state.clone();
    slabs.migrate();
    match &params.initial {
        InitialPartition::Uniform => {}
        InitialPartition::Balanced => {
            slabs.part = Partition::balanced(&slabs.histogram(params.histogram_bins)?, nslabs)?;
            slabs.migrate();
        }
        InitialPartition::Given(bounds) => {
            if bounds.len() + 1 != nslabs {
                return Err(SolverError::invalid(
                    "initial",
                    format!("{} bounds given for {nslabs} slabs", bounds.len()),
                ));
            }
            slabs.part = Partition {
                bounds: bounds.clone(),
            };
            slabs.migrate();
        }
    }
    Ok(slabs)
}

/// Scratch of phase A, kept across slabs and steps.
struct PhaseA<'a> {
    config: &'a SimConfig,
    /// Indexed by id: whether the particle is a ghost in the slab at hand.
    is_ghost: Vec<bool>,
    /// The slab's owned, dead and ghost particles.
    local: State,
}

impl PhaseA<'_> {
    /// Slab k's owned particles plus `dead` and the ghosts of the others
    /// within `width`, into `self.local`.
    fn assemble(&mut self, slabs: &Slabs, k: usize, dead: &State, ex: &mut Exchange) {
        let nslabs = slabs.owned.len();
        self.local.clone_from(&slabs.owned[k]);
        rows::append(&mut self.local, dead);
        let extent = slabs.extent(k);
        for j in (0..nslabs).filter(|&j| j != k) {
            let idx = halo::select(&slabs.owned[j], &extent, ex.width);
            if idx.is_empty() {
                continue;
            }
            let adjacent =
                j.abs_diff(k) == 1 || (slabs.period.is_some() && j.abs_diff(k) == nslabs - 1);
            ex.neighbour_only &= adjacent;
            for &i in &idx {
                self.is_ghost[slabs.owned[j].id[i as usize] as usize] = true;
            }
            ex.ghosts += idx.len() as u64;
            rows::append(&mut self.local, &rows::select(&slabs.owned[j], &idx));
        }
    }

    /// BC, SP, DC and HFC of slab k on its owned particles and ghosts;
    /// returns the owned ones with their rates (before US).
    fn rates<B: Backend>(
        &mut self,
        b: &mut B,
        slabs: &mut Slabs,
        k: usize,
        inserts: &[InflowInsert],
        ex: &mut Exchange,
        stages: &mut StageTimings,
    ) -> Result<State, SolverError> {
        let tx = Instant::now();
        let dead = slabs.take_dead(inserts.len());
        self.assemble(slabs, k, &dead, ex);
        ex.seconds += tx.elapsed().as_secs_f64();

        let t0 = Instant::now();
        b.upload(&self.local, self.config)?;
        let created = b.bc(inserts)?;
        if created != inserts.len() {
            return Err(SolverError::State(format!(
                "slab {k}: BC created {created} of {} inflow particles",
                inserts.len()
            )));
        }
        let t1 = Instant::now();
        b.sp()?;
        let t2 = Instant::now();
        b.dc()?;
        let t3 = Instant::now();
        b.hfc()?;
        let t4 = Instant::now();
        b.download(&mut self.local)?;
        stages.bc += (t1 - t0).as_secs_f64();
        stages.sp += (t2 - t1).as_secs_f64();
        stages.dc += (t3 - t2).as_secs_f64();
        stages.hfc += (t4 - t3).as_secs_f64();

        let tx = Instant::now();
        let local = &self.local;
        let mine: Vec<u32> = (0..local.len())
            .filter(|&i| !self.is_ghost[local.id[i] as usize])
            .map(|i| i as u32)
            .collect();
        for &id in &local.id {
            self.is_ghost[id as usize] = false;
        }
        let rated = rows::select(local, &mine);
        ex.seconds += tx.elapsed().as_secs_f64();
        Ok(rated)
    }
}

/// Phase B: US of every slab's `rated` particles, closing the previous
/// step of `dt_prev`, with the global (minimum) dt; the slabs' particles
/// after it go to `slabs.owned`. Returns each slab's report (None for an
/// empty slab) and the dt.
fn advance<B: Backend>(
    backends: &mut [B],
    rated: &[State],
    slabs: &mut Slabs,
    config: &SimConfig,
    cap: f64,
    dt_prev: Option<f64>,
) -> Result<(Vec<Option<UsReport>>, f64), SolverError> {
    let nslabs = backends.len();
    let mut reports: Vec<Option<UsReport>> = vec![None; nslabs];
    let us = |b: &mut B, k: usize, dt_cap: f64| -> Result<UsReport, SolverError> {
        b.upload(&rated[k], config)?;
        b.set_previous_dt(dt_prev)?;
        b.us(dt_cap)
    };
    for (k, b) in backends.iter_mut().enumerate() {
        if !rated[k].is_empty() {
            reports[k] = Some(us(b, k, cap)?);
        }
    }
    let dt = reports
        .iter()
        .flatten()
        .map(|r| r.dt)
        .fold(f64::INFINITY, f64::min);
    if !dt.is_finite() {
        return Err(SolverError::State(
            "no slab holds a particle to advance".into(),
        ));
    }
    for (k, b) in backends.iter_mut().enumerate() {
        if let Some(r) = &reports[k]
            && r.dt != dt
        {
            reports[k] = Some(us(b, k, dt)?);
        }
    }
    for (k, b) in backends.iter_mut().enumerate() {
        if reports[k].is_some() {
            b.download(&mut slabs.owned[k])?;
        } else {
            slabs.owned[k] = State::default();
        }
    }
    Ok((reports, dt))
}

/// What the slabs' reports of one step add up to.
struct StepReduction {
    diag: Diagnostics,
    /// Id of the particle that limited dt.
    limiter: Option<u32>,
    /// Slab and (slab-local) index of the first non-finite particle.
    blow_up: Option<(usize, usize)>,
}

/// Reductions: sums in f64, extremes with the particle's id.
fn reduce(reports: &[Option<UsReport>], rated: &[State], dt: f64, pool: usize) -> StepReduction {
    let mut diag = Diagnostics::default();
    let mut fastest: Option<(f64, u32)> = None;
    let mut limiter: Option<u32> = None;
    let mut blow_up: Option<(usize, usize)> = None;
    for (k, r) in reports.iter().enumerate() {
        let Some(r) = r else { continue };
        add_diag(&mut diag, &r.diag);
        if r.diag.counts.gas > 0
            && fastest.is_none_or(|(v, _)| r.diag.max_speed > v)
            && let Some(&id) = rated[k].id.get(r.diag.max_speed_index)
        {
            fastest = Some((r.diag.max_speed, id));
        }
        if r.dt == dt && limiter.is_none() {
            limiter = rated[k].id.get(r.dt_limiter).copied();
        }
        if let Some(i) = r.non_finite
            && blow_up.is_none()
        {
            blow_up = Some((k, i));
        }
    }
    diag.counts.dead += pool as u64;
    if let Some((v, id)) = fastest {
        diag.max_speed = v;
        diag.max_speed_index = id as usize;
    }
    StepReduction {
        diag,
        limiter,
        blow_up,
    }
}

/// Stops the run (with `sim.state` gathered) on a blow-up or a collapsed
/// step, as `Simulation::run` does.
fn check_step(
    sim: &mut Simulation,
    slabs: &Slabs,
    red: &StepReduction,
    dt: f64,
    cap: f64,
) -> Result<(), SolverError> {
    let diag = &red.diag;
    let dt_min = sim.config.time.dt_min_s;
    if let Some((k, i)) = red.blow_up {
        let s = site(&slabs.owned[k], sim.step, sim.time, i);
        sim.state = slabs.gather();
        return Err(SolverError::BlowUp {
            what:
                "non-finite or non-positive particle state (position, velocity, density or energy)"
                    .into(),
            site: s,
        });
    }
    if !(diag.total_energy.is_finite() && diag.mass.is_finite() && diag.max_speed.is_finite()) {
        sim.state = slabs.gather();
        let id = diag.max_speed_index;
        return Err(SolverError::BlowUp {
            what: "non-finite diagnostics (energy, mass or speed)".into(),
            site: site(&sim.state, sim.step, sim.time, id),
        });
    }
    if dt < dt_min && cap > dt_min {
        sim.state = slabs.gather();
        let id = red.limiter.map_or(usize::MAX, |i| i as usize);
        return Err(SolverError::DtCollapse {
            dt,
            dt_min,
            site: site(&sim.state, sim.step, sim.time, id),
        });
    }
    Ok(())
}

/// Migration across boundaries, then the balance check (every
/// `rebalance_every` steps): re-balances when it lowers the imbalance.
fn migrate_and_balance(
    slabs: &mut Slabs,
    params: &DecompParams,
    ex: &mut Exchange,
) -> Result<(), SolverError> {
    let nslabs = slabs.owned.len();
    ex.migrated += slabs.migrate();
    ex.since_check += 1;
    if params.rebalance_every == 0 || ex.since_check < params.rebalance_every || nslabs < 2 {
        return Ok(());
    }
    ex.since_check = 0;
    let imb = Partition::imbalance(&slabs.live_counts());
    ex.max_imbalance = ex.max_imbalance.max(imb);
    if imb > params.rebalance_threshold {
        let cand = Partition::balanced(&slabs.histogram(params.histogram_bins)?, nslabs)?;
        let mut counts = vec![0u64; nslabs];
        for s in &slabs.owned {
            for p in &s.pos {
                counts[cand.owner(p[0])] += 1;
            }
        }
        if Partition::imbalance(&counts) < imb {
            slabs.part = cand;
            ex.migrated += slabs.migrate();
            ex.rebalances += 1;
        }
    }
    Ok(())
}

/// A decomposed run between two steps.
struct Decomposed<'c> {
    config: &'c SimConfig,
    slabs: Slabs,
    ex: Exchange,
    stages: StageTimings,
    phase_a: PhaseA<'c>,
    /// Each slab's owned particles after HFC, before US's closing kick.
    rated: Vec<State>,
    /// Halo depth in kernel supports.
    depth: u32,
    dead_available: usize,
    /// The dt of the last step (the closing kick of the next US).
    dt_prev: Option<f64>,
}

impl Decomposed<'_> {
    /// One step of at most `cap` over all slabs: BC plan, halo, phase A,
    /// phase B, reductions, checks, migration and balance. Returns the
    /// step's diagnostics and dt.
    fn step<B: Backend>(
        &mut self,
        sim: &mut Simulation,
        backends: &mut [B],
        params: &DecompParams,
        cap: f64,
    ) -> Result<(Diagnostics, f64), SolverError> {
        let ex = &mut self.ex;
        // BC: the inflow due now, each insert to the slab that owns its x,
        // with as many dead particles as it will fill.
        let (slab_inserts, h_inserts) = plan_inserts(sim, &self.slabs.part, self.dead_available);
        let tx = Instant::now();
        let h = halo::h_max(self.slabs.owned.iter()).max(h_inserts);
        ex.width = halo::width(self.depth, h);
        ex.seconds += tx.elapsed().as_secs_f64();

        // Phase A: BC, SP, DC, HFC on owned + ghosts; keep the owned rates.
        for (k, b) in backends.iter_mut().enumerate() {
            self.rated[k] = if self.slabs.owned[k].is_empty() && slab_inserts[k].is_empty() {
                State::default()
            } else {
                let stages = &mut self.stages;
                self.phase_a
                    .rates(b, &mut self.slabs, k, &slab_inserts[k], ex, stages)?
            };
        }

        // Phase B: US on the owned particles with the global (minimum) dt.
        let t0 = Instant::now();
        let (reports, dt) = advance(
            backends,
            &self.rated,
            &mut self.slabs,
            self.config,
            cap,
            self.dt_prev,
        )?;
        self.stages.us += t0.elapsed().as_secs_f64();

        let red = reduce(&reports, &self.rated, dt, self.slabs.pool.len());
        check_step(sim, &self.slabs, &red, dt, cap)?;
        self.dead_available = red.diag.counts.dead as usize;
        if let Some(book) = &mut sim.inflow {
            book.advance(dt);
        }
        self.dt_prev = Some(dt);

        let tx = Instant::now();
        migrate_and_balance(&mut self.slabs, params, ex)?;
        ex.seconds += tx.elapsed().as_secs_f64();
        Ok((red.diag, dt))
    }
}

/// Runs `sim` to `t_end` with one slab per backend. On return (also on a
/// blow-up) `sim.state` holds all particles ordered by id; snapshots are
/// gathered the same way. Indices in diagnostics and errors are ids.
pub fn run<B: Backend>(
    sim: &mut Simulation,
    backends: &mut [B],
    params: &DecompParams,
    t_end: f64,
    observer: &mut dyn Observer,
) -> Result<DecompSummary, SolverError> {
    let nslabs = backends.len();
    validate(sim, nslabs, params, t_end)?;
    let config = sim.config.clone();
    let n_total = sim.state.len();

    let start = Instant::now();
    let tx = Instant::now();
    let slabs = initial_slabs(sim, nslabs, params)?;
    let depth = params
        .halo_supports
        .unwrap_or_else(|| halo::depth_supports(&config, halo::any_fixed([&sim.state])));
    let mut d = Decomposed {
        config: &config,
        dead_available: slabs.pool.len(),
        slabs,
        ex: Exchange::new(tx.elapsed().as_secs_f64()),
        stages: StageTimings::default(),
        phase_a: PhaseA {
            config: &config,
            is_ghost: vec![false; n_total],
            local: State::default(),
        },
        rated: vec![State::default(); nslabs],
        depth,
        dt_prev: None,
    };
    let mut tally = StepTally::new();
    let mut stopped = false;
    let mut next_snapshot = sim.snapshot_interval.map(|iv| sim.time + iv);
    let eps = 1e-12 * t_end.max(1.0);

    while sim.time < t_end - eps {
        let mut cap = t_end - sim.time;
        if let Some(ns) = next_snapshot {
            cap = cap.min((ns - sim.time).max(eps));
        }
        let (diag, dt) = d.step(sim, backends, params, cap)?;
        tally.record(diag, dt, cap, t_end - sim.time);
        let step_diag = StepDiagnostics {
            step: sim.step,
            time: sim.time,
            dt,
            t_end,
            wall_s: start.elapsed().as_secs_f64(),
            diag,
            inflow_starved_rows: sim.inflow.as_ref().map_or(0, |b| b.starved),
        };
        sim.time += dt;
        sim.step += 1;
        if let Some(ns) = next_snapshot
            && sim.time >= ns - eps
        {
            let tx = Instant::now();
            sim.state = d.slabs.gather();
            d.ex.seconds += tx.elapsed().as_secs_f64();
            observer.on_snapshot(&Snapshot {
                step: sim.step,
                time: sim.time,
                state: &sim.state,
                config: &config,
            });
            next_snapshot = sim.snapshot_interval.map(|iv| ns + iv);
        }
        if observer.on_step(&step_diag) == Control::Stop {
            stopped = true;
            break;
        }
    }
    let tx = Instant::now();
    sim.state = d.slabs.gather();
    d.ex.seconds += tx.elapsed().as_secs_f64();
    let name = backends.first().map_or("none", |b| b.name());
    let run = tally.summary(
        format!("{name} x{nslabs} slabs"),
        n_total,
        sim.time,
        start.elapsed().as_secs_f64(),
        stopped,
        d.stages,
        sim.inflow.as_ref().map_or(0, |b| b.starved),
    );
    Ok(d.ex.summary(run, &d.slabs, depth))
}
