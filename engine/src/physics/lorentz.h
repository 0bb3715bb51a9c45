/* Lorentz boosts, frames and the maps between them. Pure functions in double precision; nothing
 * here knows about scenes or ray tracing.
 *
 * Conventions (c = 1): an event is (x, t). The frame moving at velocity u relative to frame S
 * has coordinates
 *     t' = gamma (t - u.x),   x' = x + k (u.x) u - gamma u t,   k = gamma^2 / (gamma + 1),
 * where k replaces (gamma - 1) / beta^2 so that beta = 0 needs no special case. A backward ray
 * from event (x, t) with unit direction d is the set of events (x + s d, t - s), s > 0; its
 * direction transforms by aberration and its parameter s is stretched by gamma (1 + u.d), the
 * inverse of the Doppler factor D = nu_receiver / nu_source. */
#ifndef REL_PHYSICS_LORENTZ_H
#define REL_PHYSICS_LORENTZ_H

#include "vec3.h"

typedef struct rel_event {
    rel_vec3 x;
    double t;
} rel_event;

/* A pure boost by velocity u, with the derived quantities every use needs. */
typedef struct rel_boost {
    rel_vec3 u;            /* velocity, |u| < 1 */
    rel_vec3 u_hat;        /* unit direction of u; the zero vector when u = 0 */
    double beta;           /* |u| */
    double gamma;          /* 1 / sqrt((1 - beta)(1 + beta)) */
    double k;              /* gamma^2 / (gamma + 1) */
    double one_minus_beta; /* 1 - beta, computed without cancellation */
} rel_boost;

/* A 4x4 Lorentz matrix acting on (x, y, z, t) column vectors; index 3 is time. */
typedef struct rel_lorentz {
    double m[4][4];
} rel_lorentz;

/* An inertial frame: lab coordinates X map to frame coordinates boost(X - origin). */
typedef struct rel_frame {
    rel_boost boost;   /* velocity of the frame in the lab */
    rel_event origin;  /* lab event that is the frame's origin */
} rel_frame;

/* The map from frame A's coordinates to frame B's, composed through the lab: first A to the lab,
 * then the lab to B. Keeping the two boosts (instead of one boost by the relativistically added
 * velocity) keeps the Thomas-Wigner rotation, and each step uses the cancellation-free forms. */
typedef struct rel_frame_map {
    rel_boost lab_from_a;   /* the boost by -u_A */
    rel_vec3 shift_x;       /* origin_A - origin_B, spatial part */
    double shift_t;         /* origin_A - origin_B, time part */
    rel_boost b_from_lab;   /* the boost by u_B */
} rel_frame_map;

/* Initialises a boost. Returns 0, or -1 if u is not finite or |u| >= 1 (b is then the identity). */
int rel_boost_init(rel_boost *b, rel_vec3 u);

/* Lorentz factor of velocity u (|u| < 1), computed as 1 / sqrt((1 - beta)(1 + beta)). */
double rel_gamma(rel_vec3 u);

/* Maps an event into the frame moving at b->u. */
rel_event rel_boost_event(const rel_boost *b, rel_event e);

/* Maps an event from the frame moving at b->u back into the frame b was defined in. */
rel_event rel_boost_event_inverse(const rel_boost *b, rel_event e);

/* Maps the unit direction d of a backward ray into the frame moving at b->u (aberration).
 * *stretch receives gamma (1 + u.d) = 1 / D: a ray parameter s becomes s * stretch. The result is
 * a unit vector. Stable for d anti-parallel to u, where 1 + u.d is tiny. */
rel_vec3 rel_boost_backward_dir(const rel_boost *b, rel_vec3 d, double *stretch);

/* Doppler factor D = nu_receiver / nu_source = 1 / (gamma (1 + u.d)) for a source moving at u
 * relative to the receiver, seen in unit direction d (from receiver to source). */
double rel_doppler_factor(rel_vec3 u, rel_vec3 d);

/* Ratio of solid angles dOmega_receiver / dOmega_source = 1 / D^2 for Doppler factor D. */
double rel_solid_angle_ratio(double doppler);

/* The 4x4 matrix of the boost into the frame moving at b->u. */
rel_lorentz rel_lorentz_from_boost(const rel_boost *b);

/* Matrix product a * b (apply b first). */
rel_lorentz rel_lorentz_mul(const rel_lorentz *a, const rel_lorentz *b);

/* Applies a Lorentz matrix to an event (as a column vector). */
rel_event rel_lorentz_apply(const rel_lorentz *m, rel_event e);

/* Lab event to frame coordinates and back. */
rel_event rel_frame_from_lab(const rel_frame *f, rel_event lab);
rel_event rel_frame_to_lab(const rel_frame *f, rel_event local);

/* The map from frame a's coordinates to frame b's. */
rel_frame_map rel_frame_map_between(const rel_frame *a, const rel_frame *b);

/* Applies the map to an event. */
rel_event rel_frame_map_event(const rel_frame_map *m, rel_event e);

/* Maps a backward-ray direction; *stretch receives the product of both steps' stretches. */
rel_vec3 rel_frame_map_backward_dir(const rel_frame_map *m, rel_vec3 d, double *stretch);

/* The linear part of the map as one 4x4 matrix (for tests and analysis). */
rel_lorentz rel_frame_map_matrix(const rel_frame_map *m);

#endif
