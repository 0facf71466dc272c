"""Every numerical tolerance the tests use, named once.

Each section belongs to one area; add a constant here rather than a literal in a test.
Goals quoted from the issues are marked with the issue that set them.
"""

# --- round-off and printed digits (any area) ----------------------------------------------
# A closed form or identity recomputed in the test from the same inputs: round-off of a few
# dozen operations, twelve orders below a wrong formula, a factor 2 or a sign.
ROUND_OFF_RTOL = 1e-12
FEW_ULP_RTOL = 1e-14             # one or two operations apart (a product, a sum of two terms)
# A value the paper prints, to half a unit of its last printed digit.
PRINTED_1DP_ABS = 0.05
PRINTED_2DP_ABS = 0.005
PRINTED_3DP_ABS = 5e-4
PRINTED_4DP_ABS = 5e-5

# --- dynamics (model, modes, sweeps) ---------------------------------------------------
DYN_MATRIX_RTOL = 1e-12          # layout-derived K vs eq. 15, symmetry, M-orthonormality (relative to max |entry|)
DYN_FREQ_RTOL = 1e-9             # frequencies vs closed forms / per-point solution / scipy (issue 3: 1e-9)
DYN_RIGID_HZ_RTOL = 1e-7         # rigid-body frequency relative to the highest frequency
DYN_SHAPE_ATOL = 1e-9            # mode-shape components (mass-normalised, compared after scaling)
DYN_FRF_RTOL = 1e-9              # FRF identities (reciprocity, static limit, modal vs direct solve)
DYN_FRF_PEAK_REL_HZ = 2e-3       # |peak frequency - natural frequency| / f_n on a 0.01 Hz grid, 0.5 % damping
# A mode coupled to the others only through Z_g = 0.1 mm against its uncoupled closed form, through
# the crossings with the torsion modes (the coupling's share there); a missing sqrt or a factor 2 is 40 % off
DYN_WEAK_COUPLING_RTOL = 0.02

# --- identification: FRF estimation and modal extraction -------------------------------
SPECTRA_MATCH_SCIPY_RTOL = 1e-10  # issue 4: same numbers as scipy.signal.csd / welch
# The temporaries of one FFT call of the segment spectra for any record length (four channels of
# 5e7 samples held 6.4 GB of them before segments were blocked): a bound, not a setting.
SPECTRA_BLOCK_WORKING_SET_MAX_BYTES = 16 * 2**20
# Welch sums streamed block by block against every segment's FFT summed at once: the same products
# added in another order. Measured at most 2e-12 of the largest value (H2 of two inputs, whose
# solve amplifies it), 1e-14 elsewhere; a block dropped or counted twice is 1 / n_blocks off
WELCH_STREAMED_RTOL = 1e-10
# The peak of a streamed Welch estimate's allocations (tracemalloc), whatever the record's length:
# a block of segments (SEGMENT_BLOCK_BYTES of working set), its samples and the sums; measured
# 9.1 MiB for 4 channels of 5e5, 2e6 and 8e6 samples (every segment's FFT: 31, 123 and 492 MiB)
WELCH_STREAM_PEAK_MAX_BYTES = 16 * 2**20
FRF_NOISE_FREE_RTOL = 2e-3  # noise-free FIR system: only Hann-window leakage of the short FIR remains
FRF_NOISY_RTOL = 0.03  # H1/H2 with 400 averages and the other side's noise: random error ~1/sqrt(n_avg)
FRF_BIASED_MIN_RATIO = 0.15  # the biased estimator is off by at least this fraction (noise/signal = 0.5)
COHERENCE_NOISE_FREE_ATOL = 2e-3  # noise-free FIR system: coherence 1 up to Hann leakage of its memory
SYNTHESIS_EXACT_RTOL = 1e-9  # closed forms against each other (same maths, rounding only)
SYNTHESIS_NUMERIC_RTOL = 2e-3  # closed-form pulse response against fine-grid numerical convolution
SYNTHESIS_MASS_LINE_RTOL = 1e-4  # a free body's accelerance far below its first elastic mode is 1 / m_total, to about (f / f_1)^2
SYNTHESIS_NOISE_LEVEL_RTOL = 0.05  # the added noise's sample RMS against its setting over 10 240 samples: 1 / sqrt(2 n) = 0.7 %, seven sigma
MODAL_NOISE_FREE_FREQUENCY_RTOL = 1e-4  # LSCF on exact synthesised FRFs
MODAL_NOISE_FREE_DAMPING_RTOL = 1e-3
# The damping an exponential window adds, as the difference of two extractions of the same exact FRFs
# (with and without the correction): their fits' rounding (1e-10 seen), where the first-order 1 / (w_n tau) is 8e-4 off
MODAL_WINDOW_SHIFT_RTOL = 1e-8
MODAL_HAMMER_FREQUENCY_RTOL = 0.005  # issue 4 goal: 5-hit hammer records, 2 % damping, 1 % noise
MODAL_HAMMER_DAMPING_RTOL = 0.15  # issue 4 goal, after exponential-window correction
MODAL_PEAK_FREQUENCY_RTOL = 0.005  # peak picking on exact FRFs with 0.25 Hz lines
MODAL_PEAK_DAMPING_RTOL = 0.15  # half-power damping, isolated modes, >= 6 lines per half-power band
MODAL_SHAPE_MAC_MIN = 0.99  # identified vs true shape
# MPD (degrees) and MPC (0 ... 1) of exact shapes (a real mode, a rotated real mode, two equal components
# 90 degrees apart): the round-off of an SVD of a few components, where a wrong formula is degrees off
MODE_INDICATOR_ABS = 1e-12
MODAL_MPC_REAL_MIN = 0.99  # proportional damping: real modes
BEAM_FREQUENCY_RTOL = 0.02  # measured beam vs the nominal 52/142/279/460/687/959 Hz (rounded values)
BEAM_VS_SDYPY_FREQUENCY_RTOL = 0.001  # issue 4: frequencies agree with sdypy-EMA within 0.1 %
# The beam's 901 Hz damping refined on windows of +-6 ... 15 lines from three starting poles (0.054-0.2 %)
# against the one the product reports: measured 0.114-0.119 % against 0.112 % (6 %); a damping the
# data did not fix would follow the start or the window by tens of percent
BEAM_901_DAMPING_WINDOW_RTOL = 0.1
# sdypy-EMA's own LSFD misfit on 891-911 Hz with the product's 901 Hz pole over that with sdypy's:
# measured 0.19; below this, the data prefer the product's pole by far more than round-off or the
# pole's last digits move either misfit
BEAM_901_MISFIT_RATIO_MAX = 0.5
# the same ratio at the five real hits' 900 Hz mode (895-905 Hz; the product's 0.141 % against sdypy-EMA's
# own order-100 pole at 0.106 %): measured 0.14 (0.10 since the refinement's damping floor), and at its
# 851.5 Hz mode (847-856 Hz; 0.114 % against 0.101 %): measured 0.22
HITS_MISFIT_RATIO_MAX = 0.5

# --- identification: friction and mass -------------------------------------------------
# Issue 4 accuracy goals on steady-state points with 1 % noise over 0.2 mm/s ... 0.25 m/s.
FRICTION_COULOMB_STATIC_RTOL = 0.05  # F_C and F_S (issue 4)
FRICTION_VISCOUS_RTOL = 0.10  # F_v (issue 4), with a realistic F_v
FRICTION_STRIBECK_VELOCITY_RTOL = 0.10  # v_s: not an issue goal, checked as well
FRICTION_DELTA_RTOL = 0.10  # free delta recovered
FRICTION_MODEL_JACOBIAN_RTOL = 1e-6  # analytic vs central-difference Jacobian
FRICTION_AT_REST_RTOL = 1e-9  # eq. 20 at v = 1e-12 m/s is F_S to the viscous term's F_v v / F_S ~ 1e-12, and the Stribeck term's (v / v_s)^delta
FRICTION_PLATEAU_FORCE_RTOL = 0.01  # plateau mean force vs the model at the plateau velocity
FRICTION_PLATEAU_VELOCITY_RTOL = 0.01  # plateau mean velocity vs the commanded one
FRICTION_DRIFTING_PLATEAU_VELOCITY_RTOL = 0.1  # a hand-moved stroke's plateau speed, which drifts by 25 % within the stroke
FRICTION_DERIVATIVE_RTOL = 1e-9  # local-polynomial derivative of a quadratic is exact
FRICTION_REAL_ROBUST_SCALE_FRACTION = 0.05  # real data: robust residual scale / force level
FRICTION_EXACT_RTOL = 1e-12  # a statistic of the fit (rmse) recomputed from its parameters: summation order only
# The real sweep test_data_1.csv above 0.8 m/s is a straight line to 2e-5 N; eq. 20 fitted to all of
# it (pre-sliding loops at the reversals included) lies within 0.72 % of that line there
FRICTION_REAL_COULOMB_LINE_RTOL = 0.01
MASS_RTOL = 0.02  # mass from noisy constant-acceleration cycles with friction removed
MASS_IDENTITY_RTOL = 1e-12  # eq. 14's m_eq = m_r + m_y + share rearranged: round-off of ~650 kg sums only
MASS_OFFSET_STDERRS = 4.0  # a fitted constant force within this many standard errors (residual scale / sqrt(n)) of the truth

FRICTION_CI_COVERAGE_MIN = 0.85  # share of 40 draws whose 95 % interval holds the truth

# --- identification: model updating ----------------------------------------------------
UPDATE_STIFFNESS_RTOL = 0.02     # issue 4: recover stiffness within 2 % from noise-free frequencies
UPDATE_FREQ_RTOL = 1e-6          # fitted model frequencies vs noise-free targets

# --- the paper presets and the Z_g identities (issue 15) -------------------------------
PRESET_TABLE3_RTOL = 0.01        # issue 15: the preset reproduces Table 3's frequencies within 1 %
PRESET_FIGURE_END_RTOL = 0.01    # issue 15: and the model end points of Figs. 10-12 within 1 %
PRESET_SHAPE_MAC_MIN = 0.9       # issue 15: Table 3's clear printed vectors at MAC >= 0.9
PRESET_FIT_ABOVE_FLOOR = 1e-3    # the preset fit's rms above the closed-form floor of the f_3 f_5 identity (2e-5 seen: the w_4 MAC term)
ZG_IDENTITY_RTOL = 1e-10         # product / sum identities of eq. 14-15 for random rigs: round-off only
READING_EQUAL_RTOL = 1e-15       # rotor inertia + lead vs the same reflected mass typed in: one multiplication

# --- mode identity and the Z_g = 0 prediction (issue 25) ---------------------------------
ZG0_PREDICTION_GOAL = 0.015      # issue 25: from Table 4's Z_g = 0 frequencies alone, 300 mm within 1.5 % of 112.9 / 361.7 Hz
IDENTITY_RECOVERY_RTOL = 1e-6    # noise-free synthetic campaign: the chosen hypothesis's fit and prediction against the truth
TORSION_SHIFT_RTOL = 1e-4        # the torsion modes' move from 0 to 300 mm at X_g = 0 (unequal nut DOFs only)

# --- job kinds end to end (upload -> job -> result) -------------------------------------
JOB_FRF_RTOL = 0.05            # H1 of a band-pass filter, 60 averages of white noise
JOB_MODAL_FREQ_RTOL = 0.01     # beam modes vs the README's nominal values (52, 142, ... Hz)
JOB_FIT_RESIDUAL = 0.2         # LSFD model vs measured beam FRF, relative 2-norm over the band
JOB_FRICTION_RTOL = 0.05       # issue 4: F_C, F_S within 5 %, F_v within 10 %
JOB_MASS_RTOL = 0.02
JOB_UPDATE_RTOL = 0.02         # issue 4: stiffness within 2 % from noise-free frequencies

# --- ingest and storage round trips ----------------------------------------------------
# UFF 58 ASCII stores 6 significant digits (E13.5), so ASCII vs binary 58b of the same record
# agree to half a unit in the 6th digit (5e-6 relative) plus float32 rounding of the binary.
UFF_ASCII_VS_BINARY_RTOL = 5.1e-6
# The UFF 58 header prints the abscissa increment as E13.5: 6 significant digits.
UFF_HEADER_INCREMENT_RTOL = 5e-6
# Unit conversion (mm -> m, uN -> N, ...) is one float multiplication: a few ulp.
UNIT_CONVERSION_RTOL = 1e-15

# --- exports (UFF, MAT, Parquet read back by the peers' readers) -------------------------
# pyuff writes a complex double UFF 58 record in ASCII as E20.11: 12 significant digits, half
# a unit in the 12th digit relative; the binary 58b, MAT, Parquet and Arrow forms are exact.
UFF58_ASCII_RTOL = 5e-12
# Dataset 55 (mode shapes, frequency, damping) and 15 (node coordinates) are E13.5 only: 6
# significant digits, half a unit in the 6th.
UFF55_RTOL = 5e-6

# --- virtual bench (generator physics, writers, round trips) ----------------------------
# First-order-hold sampling of a mode multiplies its FRF by about sinc^2(f / fs): the
# simulator's transfer function is within (pi f / fs)^2 / 3 of the model FRF; this factor
# of headroom covers the aliasing terms neglected by that estimate.
VB_FOH_BOUND_FACTOR = 1.2
# Near an anti-resonance that bound, relative to |H|, vanishes while the aliasing terms it neglects do
# not: it holds there with a floor of this fraction of the FRF's peak |H| (times the bound); the worst
# pair needs 9e-6 of it (AMD EPYC)
VB_FOH_BOUND_FLOOR_OF_PEAK = 1e-3
# H1 of a noise-free random run vs the simulator's own transfer function, where |H| > 5 % of
# its peak: the worst line is at the sharp 48 Hz peak (Hann window, 0.12 Hz lines, 31 averages);
# the median line is far closer.
VB_SIM_VS_SAMPLED_FRF_MAX_RTOL = 0.05
VB_SIM_VS_SAMPLED_FRF_MEDIAN_RTOL = 2e-3  # measured 1.2e-3: Hann-window leakage of a 16384-point Welch estimate at the sharp 48 Hz peak
VB_EXACT_RTOL = 1e-12  # quantities the generator builds in closed form (friction, m a, quantisation grid)
VB_WRITER_RTOL = 1e-15  # write -> parse_file: CSV/TDMS/UFF 58b double precision give the numbers back
VB_FREQUENCY_RTOL = 0.005  # issue 4/6 goal on 5-hit hammer records, 2 % damping, 1 % noise
VB_DAMPING_RTOL = 0.15  # issue 4/6 goal
VB_FRICTION_CS_RTOL = 0.05  # F_C, F_S (issue 4/6 goal)
VB_FRICTION_VISCOUS_RTOL = 0.10  # F_v (issue 4/6 goal)
VB_MASS_RTOL = 0.02  # = MASS_RTOL of the identification section: eq. 21 masses from noisy cycles
VB_STIFFNESS_RTOL = 0.02  # issue 6: model updating returns the generating stiffness
# A grating-scale reading of the simulated stage (m): half the 0.1 um step, five sigma of the
# 0.02 um scale noise, and the error's change over the control step a 5 kHz record skips (0.13 um)
VB_SCALE_READING_ATOL = 0.05e-6 + 5 * 0.02e-6 + 0.15e-6

# --- pages (figures for the dashboard) -------------------------------------------------
# Mode-shape drawing: corner displacements are one 3x5 matrix product of mass-normalised
# shapes of order 0.1-1; a few ulp of that, in m per unit modal coordinate.
PAGES_GEOMETRY_ABS = 1e-14
# A figure's numbers drawn to PLOT_DIGITS = 5 significant digits (pages/figures/spec.py drawn): half a
# unit of the 5th relative to a leading 1, the worst case
PAGES_DRAWN_RTOL = 5e-5

# --- model against bench (modal_compare, held-out prediction, the paper reproduced) ---------
COMPARE_EXACT_RTOL = 1e-9        # the true rig against its own exact modes: round-off only
COMPARE_PREDICTION_RTOL = 1e-6   # held-out error of the true model structure updated on noise-free modes
# The stiffnesses that update returns against the truth: its frequencies meet COMPARE_PREDICTION_RTOL and a
# stiffness moves a frequency by at most half its own change (f ~ sqrt(k)), so a fraction of this; a 25 % wrong
# screw or 20 % wrong guides left unfitted is 2500 times over it
COMPARE_UPDATED_STIFFNESS_RTOL = 1e-4
COMPARE_PAPER_CELL_RTOL = 1e-12  # `ddfs paper`'s printed cells are the stored data, digit for digit
CALIBRATION_RECOVERY_RTOL = 1e-2  # issue 25: Tables 5-7 calibrations recover the sources of a synthetic campaign (bounded fits on exact targets)
COMPARE_TREND_INTERP_RTOL = 1e-4  # linear interpolation of a 50-point trend curve between its grid points
COMPARE_HAMMER_RTOL = 0.01  # error of a perturbed model against hammer-identified modes vs against the true modes (identification error ~0.5 %, twice)
COMPARE_OVERLAY_DIGITS_RTOL = 1e-5  # an FRF overlay is stored to 6 significant digits (FRF_OVERLAY_DIGITS): half a unit of the 6th

# --- closed-loop control (simulation of section 4) -------------------------------------
CONTROL_ORACLE_RTOL = 1e-9      # compiled loop vs the plain-NumPy per-step twin (issue 16), relative to max |value|
CONTROL_ENERGY_RTOL = 1e-6      # undamped, unforced, frictionless plant over 1 s (issue 16)
CONTROL_LTI_RTOL = 1e-6         # linear plant + linear controller vs scipy.signal's closed loop (issue 16)
CONTROL_ALLOCATION_RTOL = 1e-12  # an achievable five-coordinate U is allocated exactly
CONTROL_STATIC_RTOL = 1e-6     # a closed loop at rest after a 16 s dwell (slowest pole ~0.9 s: e^-18) against its static equilibrium
CONTROL_ALLOCATION_GOAL_RTOL = 1e-9  # issue 25: the centre-of-gravity split's force sum against m_total a at Z_g = 300 mm
CONTROL_CHATTER_RATIO = 10.0    # sign() gives at least this many times tanh's current RMS above 1 kHz
CONTROL_SIMD_ULP = 2.0          # the compiled loop's vectorised tanh / exp against numpy's, in units in the last place
CONTROL_SIMD_MATVEC_RTOL = 1e-14  # its matrix-vector product against numpy's (another summation order)
CONTROL_REACH_RTOL = 1e-12      # the Stribeck skip's reach against its definition: two logarithms' rounding, times p ~ 40
CONTROL_METRICS_SUM_RTOL = 1e-12  # issue 28: metrics summed in pieces of 8192 steps against numpy's pairwise mean of the whole trace (1e5 terms, ~1e-16 each)
CONTROL_COUNTED_PERIODS_ABS = 1.0  # a reference's control periods counted as its length / dt (a cost) against the whole samples the built trajectory holds
TUNE_OPTIMUM_RTOL = 0.01        # issue 28: the tuner's gain against the optimum the transfer function gives (the 1 %)
# A job's closed loop on the rig and reference a virtual-bench run was made with, against that run:
# a study's pitch at the run's grid point, relative (measured 1.8e-8: the record's samples against the loop's own) ...
CLOSED_LOOP_REPRODUCED_RTOL = 1e-6
# ... and a synchronous error (m), where the run reads or feeds back the grating scales rounded to their
# 0.1 um step (half a step each) and the job's model does not: 1.5 steps (measured 1.27e-7 on a record's
# maximum in sync_compare, 1.6e-10 on simulate's replay of a reference, AMD EPYC)
SYNC_ERROR_SCALE_STEP_ATOL = 1.5e-7

# --- identification on real records (issue 12) ------------------------------------------
IDENT_FREQUENCY_RTOL = 0.005         # issue 12: modes reported within 0.5 % in frequency ...
IDENT_FREQUENCY_RTOL_DAMPED = 0.01   # ... 1 % for modes damped above IDENT_DAMPED_ABOVE
IDENT_DAMPED_ABOVE = 0.03
IDENT_DAMPING_RTOL = 0.30            # issue 12: damping within 30 %
IDENT_FOUND_FRACTION_MIN = 0.9       # issue 12: at least 90 % of the modes, with only the band given
IDENT_SPURIOUS_FRACTION_MAX = 0.1    # issue 24, real sets not tuned on: at most one reported mode in ten not in the truth
HAMMER_VS_PLAIN_H1_RTOL = 1e-3       # issue 12: hammer H1 = plain H1 of the same samples on a clean force record
# Mode selection under 1e-12 relative perturbations of the FRFs (issue 24): the same modes, their values
# moved by no more than this (measured at worst, AMD EPYC: 1.25e-6 in frequency and 1.4e-4 in damping, on
# the roving set's broad 6 % mode, where the refinement's optimiser stops on a cost nearly flat in
# damping; 500 and 2000 times below the 0.5 % and 30 % goals).
SELECTION_PERTURBED_FREQUENCY_RTOL = 1e-5
SELECTION_PERTURBED_DAMPING_RTOL = 1e-3
# A column the tests reject among the modes alone clears the threshold it fails by at least this factor
# (measured on the demo's z hit at Z_g 300 mm, X_g 400 mm: 346.8 Hz explains 4.9 lines' worth of noise
# against min_contribution = 20 and holds 0.29 % against min_share = 5 %, AMD EPYC): no last digit decides it
SELECTION_REJECTED_MARGIN = 0.5

# Damping from free decays (tests/science/identification/free_decay.py: zoom + matrix pencil), a second
# truth of the five real hits. Noise-free decays: pole against the analytic one (measured 9e-6 in damping,
# 1e-6 in frequency: the decimation filters' stopband and the pencil's round-off) ...
FREE_DECAY_EXACT_RTOL = 1e-4
# ... five synthetic hits at the real records' amplitudes and noise, the median over the hits against the
# analytic damping: an isolated mode (neighbours 2-40 Hz away; measured at worst 3.2 % over the tests' three
# sets of five hits, 3.4 % over six, AMD EPYC) ...
FREE_DECAY_DAMPING_RTOL = 0.05
# ... each component of a pair 1 Hz apart (2066.7/2067.7 Hz, amplitude 2:1; measured -16 % to -1 % over
# three sets, -16 % to +10 % over six) and the weakest mode (3109.2 Hz, 0.07 m/s^2 at the hit, below the
# noise's rms; measured -19 % to +0.3 % over three, -31 % to +21 % over six): the decay truth there is this loose
FREE_DECAY_CLOSE_PAIR_RTOL = 0.25
FREE_DECAY_WEAK_RTOL = 0.4
# The real hits' median decay damping of a mode not flagged close, under M + 1..3 poles, the span's start
# 50 ms later or its end at 0.7 s, 100 Hz in place of 200 Hz after decimation (measured at worst 6.2 %) ...
FREE_DECAY_VARIANT_RTOL = 0.1
# ... and the five hits' decay damping at 851.5 and 900 Hz, (max - min) / median (measured 3.9 %, 7.0 %)
FREE_DECAY_HITS_SPREAD_RTOL = 0.1

# --- served limits (a real ddfs serve probed as a hostile client would) -----------------
SIGN_IN_BODY_MEMORY_MB = 50      # issue 26: a 250 MiB body to the sign-in grows the server's memory by less than this
UNIT_SCALING_RTOL = 1e-15  # a value written in uN or mm, times its unit's factor: one rounding of the product

# --- a server no job can knock over (acceptance bounds of the safe-server issue) ----------
JOB_ADDED_WRITE_DELAY_S = 1.0  # a PATCH, sign-in or upload while a long job runs: at most this slower than with none
JOB_CANCEL_S = 2.0             # a cancel of a running job, its process included, ends it within this
# h1_random_error_power against a Monte Carlo of H1 over 50 averages (20,000 trials): Bendat & Piersol's
# large-n formula has n where the exact Gaussian value has n - 1 (2 % at n = 50), plus 1 % sampling error
# (measured +1.4 %)
H1_RANDOM_ERROR_RTOL = 0.05
# a 0.05 % mode refined from a start 18 times too damped (0.9 %, as the real hits' 857.9 Hz column): its
# damping within this of the truth's at 0.2 % noise and 1 Hz lines (measured +0.34 %)
REFINED_FROM_ABOVE_DAMPING_RTOL = 0.05
# The peak search's noise gate on pure noise (test_peak_search, Monte Carlo at tail 1e-2, 8,750 lines per
# case, about 90 false alarms at the tail): the rate over the tail within this factor either way. Measured:
# 0.90-1.23 against the stated mean; 0.86-1.73 against the median of the data around (its 38 lines' spread);
# before, 5.4 for one FRF against the median and 3.7 / 15 for noise two / ten FRFs share
NOISE_GATE_FALSE_ALARM_FACTOR = 2.5
