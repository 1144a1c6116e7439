/* Compiled twins of ur5_hd's two MuJoCo callbacks (loaded by ur5_hd/native/__init__.py).
 *
 * hd_passive: the passive forces of the harmonic drive that MuJoCo's own elements lack, the
 *   same sums in the same order as the Python callback of ur5_hd.arm.Arm (see there for
 *   the physics): the stiffness curve T at the true torsion x = s + e(theta), the
 *   Maxwell-slip element h = k (x - z) with its dead zone, and the rotor's share of the
 *   transmission error. One entry per compiled model (the arm, its finite-difference
 *   copies, a drive rig); a model without an entry gets nothing added.
 * hd_control: the state feedback tau_w = offset[k] - Kc [qpos, qvel + lead qacc] of
 *   ur5_hd.control.controller.Controller, evaluated once per control period at the
 *   period's first physics step (MuJoCo calls mjcb_control in every mj_forward; the period
 *   starts when d->time reaches t0 + k period), which also records the state and the
 *   command of the period, as ur5_hd.simulation.closed_loop does.
 *
 * Only mjData's documented arrays are read and written; nothing is allocated. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include <mujoco/mjdata.h>
#include <mujoco/mjmodel.h>

#define HD_MAX_MODELS 64
#define HD_MAX_JOINTS 6
/* per joint, as doubles: iq_t iq_s iq_z iv_t iv_s iv_z native k1 dk2 p1 dk3 p2 k F a2 a1 n2 a2n2 */
#define HD_NPARAM 18
#define HD_ABI_VERSION 3

typedef struct {
  int iq_t, iq_s, iq_z, iv_t, iv_s, iv_z; /* qpos / dof addresses of theta, s, z (z: -1) */
  int native;                             /* the curve is MuJoCo's own spring on s */
  double k1, dk2, p1, dk3, p2;            /* curve: K1 [Nm/rad] and two dead bands */
  double k, F;                            /* slip element: stiffness [Nm/rad], slip torque [Nm] */
  double a2, a1, n2, a2n2;                /* transmission error e = a2 sin(n2 th) + a1 sin(th) */
} hd_joint;

typedef struct {
  const mjModel* m;
  int n;
  int all_k1; /* native curve, slip element and transmission error on every joint */
  hd_joint j[HD_MAX_JOINTS];
} hd_entry;

static hd_entry registry[HD_MAX_MODELS];
static int n_registry = 0;

int hd_abi(void) { return HD_ABI_VERSION * 10000 + HD_NPARAM * 100 + HD_MAX_JOINTS; }

static hd_entry* find(const mjModel* m) {
  for (int i = 0; i < n_registry; i++)
    if (registry[i].m == m) return &registry[i];
  return NULL;
}

/* Register (or replace) the tables of model m: n joints of HD_NPARAM doubles each. */
int hd_register(const mjModel* m, int n, const double* p) {
  if (n < 1 || n > HD_MAX_JOINTS) return -2;
  for (int i = 0; i < n; i++) { /* every address inside this model's qpos / dofs */
    const double* r = p + i * HD_NPARAM;
    for (int a = 0; a < 6; a++) {
      int lim = a < 3 ? m->nq : m->nv, v = (int)r[a];
      if (v >= lim || v < ((a == 2 || a == 5) ? -1 : 0)) return -3;
    }
  }
  hd_entry* e = find(m);
  if (!e) {
    if (n_registry == HD_MAX_MODELS) return -1;
    e = &registry[n_registry++];
  }
  e->m = m;
  e->n = n;
  e->all_k1 = 1;
  for (int i = 0; i < n; i++, p += HD_NPARAM) {
    hd_joint* j = &e->j[i];
    j->iq_t = (int)p[0]; j->iq_s = (int)p[1]; j->iq_z = (int)p[2];
    j->iv_t = (int)p[3]; j->iv_s = (int)p[4]; j->iv_z = (int)p[5];
    j->native = p[6] != 0.0;
    j->k1 = p[7]; j->dk2 = p[8]; j->p1 = p[9]; j->dk3 = p[10]; j->p2 = p[11];
    j->k = p[12]; j->F = p[13];
    j->a2 = p[14]; j->a1 = p[15]; j->n2 = p[16]; j->a2n2 = p[17];
    /* the configuration of Arm._make_passive's branch-free loop: native curve, slider and
       transmission error */
    if (!(j->native && j->iv_z >= 0 && (j->a2n2 != 0.0 || j->a1 != 0.0))) e->all_k1 = 0;
  }
  return 0;
}

void hd_unregister(const mjModel* m) {
  for (int i = 0; i < n_registry; i++)
    if (registry[i].m == m) {
      registry[i] = registry[--n_registry];
      return;
    }
}

/* T(s) [Nm]: K1 s plus the two dead-band springs (StiffnessCurve.torque_scalar). */
static double curve(const hd_joint* j, double s) {
  double t = j->k1 * s;
  double a = s < 0 ? -s : s;
  if (a > j->p1) {
    double e = j->dk2 * (a - j->p1);
    if (a > j->p2) e += j->dk3 * (a - j->p2);
    t += s > 0 ? e : -e;
  }
  return t;
}

static double dead_zone(double h, double F) {
  return h > F ? h - F : (h < -F ? h + F : 0.0);
}

void hd_passive(const mjModel* m, mjData* d) {
  const hd_entry* e = find(m);
  if (!e) return;
  const mjtNum* q = d->qpos;
  mjtNum* out = d->qfrc_passive;
  if (e->all_k1) { /* the default gear: Arm._make_passive's loop without branches */
    for (int i = 0; i < e->n; i++) {
      const hd_joint* j = &e->j[i];
      double s = q[j->iq_s], th = q[j->iq_t];
      double x2 = j->n2 * th;
      double te = j->a2 * sin(x2) + j->a1 * sin(th);
      double x = s + te, tx, dt;
      if (-j->p1 < x && x < j->p1 && -j->p1 < s && s < j->p1) {
        tx = j->k1 * x;
        dt = j->k1 * te;
      } else {
        tx = curve(j, x);
        dt = tx - curve(j, s);
      }
      double h = j->k * (x - q[j->iq_z]);
      out[j->iv_s] -= dt + h;
      out[j->iv_z] += dead_zone(h, j->F);
      out[j->iv_t] -= (tx + h) * (j->a2n2 * cos(x2) + j->a1 * cos(th));
    }
    return;
  }
  for (int i = 0; i < e->n; i++) {
    const hd_joint* j = &e->j[i];
    double s = q[j->iq_s], x, tx, dt, de;
    if (j->a2n2 == 0.0 && j->a1 == 0.0) { /* no transmission error: x = s */
      x = s;
      tx = j->native ? 0.0 : curve(j, s);
      dt = tx;
      de = 0.0;
    } else {
      double th = q[j->iq_t], x2 = j->n2 * th;
      double te = j->a2 * sin(x2) + j->a1 * sin(th);
      de = j->a2n2 * cos(x2) + j->a1 * cos(th);
      x = s + te;
      tx = curve(j, x);
      dt = j->native ? tx - curve(j, s) : tx;
    }
    if (j->iv_z >= 0) {
      double h = j->k * (x - q[j->iq_z]);
      out[j->iv_s] -= dt + h;
      out[j->iv_z] += dead_zone(h, j->F);
      tx += h;
    } else {
      out[j->iv_s] -= dt;
    }
    if (de != 0.0) out[j->iv_t] -= tx * de;
  }
}

/* ---- the controller ---------------------------------------------------------------- */

typedef struct {
  const mjModel* m;
  const mjData* d;
  int n, k, nu, nz;
  const int* act;       /* (nu,) ctrl indices */
  const double* offset; /* (n, nu) */
  const double* Kc;     /* (nu, nz) */
  double* Z;            /* (n, nz) state at the start of each period */
  double* U;            /* (n, nu) command of each period */
  double t0, period, half_step;
  double lead; /* [s]: the velocity read is qvel + lead qacc (see hd_control) */
} hd_ctl;

static hd_ctl ctl;
static int ctl_on = 0;

int hd_control_begin(const mjModel* m, const mjData* d, int n, int nu, const int* act,
                     const double* offset, const double* Kc, double* Z, double* U,
                     double t0, double period, double lead) {
  if (n < 1 || nu < 1) return -1;
  for (int i = 0; i < nu; i++)
    if (act[i] < 0 || act[i] >= m->nu) return -2;
  ctl.m = m; ctl.d = d; ctl.n = n; ctl.k = 0; ctl.nu = nu; ctl.nz = m->nq + m->nv;
  ctl.act = act; ctl.offset = offset; ctl.Kc = Kc; ctl.Z = Z; ctl.U = U;
  ctl.t0 = t0; ctl.period = period; ctl.half_step = 0.5 * m->opt.timestep; ctl.lead = lead;
  ctl_on = 1;
  return 0;
}

void hd_control_end(void) { ctl_on = 0; }

/* Periods commanded so far. */
int hd_control_periods(void) { return ctl.k; }

void hd_control(const mjModel* m, mjData* d) {
  if (!ctl_on || m != ctl.m || d != ctl.d || ctl.k >= ctl.n) return;
  if (d->time < ctl.t0 + ctl.k * ctl.period - ctl.half_step) return; /* inside a period */
  const int nq = m->nq, nv = m->nv, nz = ctl.nz, nu = ctl.nu;
  double* z = ctl.Z + (size_t)ctl.k * nz;
  memcpy(z, d->qpos, sizeof(double) * nq);
  memcpy(z + nq, d->qvel, sizeof(double) * nv);
  /* after the first period, qacc is the last step's: the velocity at the sample instant */
  if (ctl.lead != 0.0 && ctl.k > 0)
    for (int c = 0; c < nv; c++) z[nq + c] += ctl.lead * d->qacc[c];
  double* u = ctl.U + (size_t)ctl.k * nu;
  const double* off = ctl.offset + (size_t)ctl.k * nu;
  for (int i = 0; i < nu; i++) {
    const double* row = ctl.Kc + (size_t)i * nz;
    double acc = 0.0;
    for (int c = 0; c < nz; c++) acc += row[c] * z[c];
    u[i] = off[i] - acc;
    d->ctrl[ctl.act[i]] = u[i];
  }
  ctl.k++;
}
