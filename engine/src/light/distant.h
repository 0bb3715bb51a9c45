/* Distant lights (Blender's sun): a disk on the sky in the light's own frame, aberrated into the
 * frame of whoever sees it. */
#ifndef REL_LIGHT_DISTANT_H
#define REL_LIGHT_DISTANT_H

#include "../scene/scene.h"

/* A backward-ray direction of a source frame (given by its boost to the lab; NULL for the
 * classical snapshot, which has no aberration) in a distant light's frame; *stretch receives
 * the ray-parameter scale of the map. */
rel_vec3 rel_distant_from_source(const rel_boost *lab_from_source, const rel_distant_light *l,
                                 rel_vec3 d, double *stretch);

/* 1 when the light's disk holds the direction d_light (of the light's frame). */
int rel_distant_covers(const rel_distant_light *l, rel_vec3 d_light);

/* The light-sampling density, in the source frame, of a direction inside a distant light's disk
 * when one of `count` lights is chosen uniformly: uniform over the disk's solid angle in the
 * light's frame, times the Jacobian (stretch from source to light, squared). */
double rel_distant_pdf(const rel_distant_light *l, uint32_t count, double stretch_source_light);

/* A direction in the light's disk, uniform in its own frame, from two uniform numbers, mapped
 * into the frame of lab_from_target's boost (NULL: the classical snapshot); *stretch receives
 * the ray-parameter scale of the map from the light's frame to the target's. */
rel_vec3 rel_distant_sample(const rel_distant_light *l, const rel_boost *target_from_lab,
                            double u1, double u2, double *stretch);

#endif
