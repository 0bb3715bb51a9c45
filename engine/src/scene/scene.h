/* The scene as described: materials, images, meshes and lights, checked as they are added.
 * What rendering builds from it (motion groups, BVHs) lives in accel/. */
#ifndef REL_SCENE_SCENE_H
#define REL_SCENE_SCENE_H

#include "relativistic.h"
#include "../physics/lorentz.h"

/* No register: a closure field a node program does not drive. */
#define REL_NO_REGISTER UINT32_MAX

/* A material's node program as checked (scene/program.c); shade/program.c runs it. */
typedef struct rel_program {
    rel_node_op *ops;          /* the operations to run (the BIND ops taken out) */
    uint32_t op_count;
    float *data;               /* the registers' initial values, then the tables */
    uint32_t register_count, data_count;
    uint32_t bind[REL_MAX_MATERIAL_CLOSURES][REL_BIND_COUNT]; /* register or REL_NO_REGISTER */
    int uses_blackbody;        /* has a REL_OP_BLACKBODY (the scene's table is built) */
} rel_program;

/* The blackbody colours REL_OP_BLACKBODY interpolates: REL_BLACKBODY_NODES RGB entries at
 * temperatures evenly spaced in log T from REL_BLACKBODY_MIN_K to REL_BLACKBODY_MAX_K. */
#define REL_BLACKBODY_NODES 1024
#define REL_BLACKBODY_MIN_K 800.0
#define REL_BLACKBODY_MAX_K 1e7

/* Checks a material's or the World's program (every register, table, image and closure in
 * range, every mode known) and copies it into *out; the error names the owner ("material 'x'")
 * and the operation. */
rel_result rel_program_adopt(rel_context_t ctx, const char *owner, const rel_material_desc *d,
                             uint32_t closure_count, uint32_t image_count, rel_program *out);

void rel_program_free(rel_program *p);

typedef struct rel_material {
    char *name;
    rel_closure_desc closures[REL_MAX_MATERIAL_CLOSURES]; /* checked; shade/ turns them into
                                                             BSDFs at each hit */
    uint32_t closure_count;
    float emission[3];         /* scene-linear colour emitted (a blackbody's colour included) */
    float emission_filter[3];  /* the description's emission: a blackbody's strength per channel */
    double emission_kelvin;    /* 0, or the blackbody temperature */
    double emission_scale;     /* the blackbody's normalisation to luminance 1 */
    rel_program program;       /* the node program driving the closures (op_count 0: none) */
} rel_material;

typedef struct rel_image {
    char *name;
    float *rgba;               /* width * height * 4, rows from the bottom; or NULL and: */
    uint8_t *rgba8;            /* the same as bytes (an 8-bit image, value / 255) */
    uint32_t width, height;
    int srgb;                  /* values are sRGB-encoded: decode after interpolation */
} rel_image;

typedef struct rel_mesh {
    char *name;
    int borrowed;              /* an instance: the arrays below are `source`'s, not its own */
    uint32_t source;           /* with borrowed: the mesh that owns them (never an instance) */
    uint32_t instances;        /* how many instances borrow this mesh's arrays */
    int moved;                 /* placed anew (rel_scene_set_mesh_placement) since its group's
                                  structures were built */
    float *positions;          /* vertex_count * 3, object coordinates of the proper shape */
    uint32_t *indices;         /* triangle_count * 3 */
    float *corner_normals;     /* NULL or triangle_count * 9, object coordinates */
    float *vertex_normals;     /* NULL or vertex_count * 3 (used without corner normals) */
    float *corner_uvs;         /* NULL or triangle_count * 6 */
    float *corner_tangents;    /* NULL or triangle_count * 12: tangent (object) and sign */
    float *corner_attribute;   /* NULL or triangle_count * 12: RGBA per corner */
    float object_color[4];     /* Object Info: colour and alpha, random, pass index */
    float object_random, object_pass_index;
    uint32_t *material_indices;/* triangle_count */
    size_t vertex_count, triangle_count;
    double linear[3][3];       /* world from object, without the translation */
    double normal_matrix[3][3];/* inverse transpose of linear: object normals to world */
    rel_vec3 velocity;
    rel_vec3 anchor;           /* the object's origin in the world at reference_time */
    double reference_time;
    double alive_from, alive_until; /* the lab times during which this placement exists (a
                                  piece of a world-line): -inf and +inf unless set */
    rel_vec3 spin;             /* its material turns about its origin at this angular velocity
                                  (radians per unit time of its rest frame, world axes; zero:
                                  it does not turn) */
    int one_sided_emission;    /* emits only from the front */
    int camera_invisible;      /* a light: camera rays pass through it, and every other ray
                                  goes on beyond it, taking no bounce */
    double sphere_radius;      /* > 0: a sphere light, intersected exactly: a sphere of this
                                  radius about the object's origin (its positions are only its
                                  bounding box's corners, its one triangle a placeholder that is
                                  never traced) */
    int rectangle;             /* a rectangle light: its two triangles (0 1 2, 0 2 3) are one
                                  emitter, sampled by solid angle */
    int closed;                /* a dielectric's mesh whose every edge is shared by exactly
                                  two of its triangles: it encloses a medium light is slower in
                                  (an open one, a pane of one surface, does not); set by
                                  rel_mesh_find_closed when the render-time structures are
                                  built, 0 for every other mesh */
    float bounds_lo[3], bounds_size[3]; /* object-space bounding box: generated coordinates */
    float box_lo[3], box_hi[3];/* the vertices' object-space bounding box (every mesh's, set
                                  when it is added): where instances of it can be */
    int spot;                  /* emission shaped by a spot cone */
    rel_vec3 spot_axis;        /* unit, world axes */
    double spot_cos_half, spot_smooth;
    int spot_scaled;           /* Cycles 4: no cosine; the cone stretched by the scale: */
    rel_vec3 spot_u, spot_v, spot_w; /* world axes of the light over its scale on each */
    int spread;                /* an area light's narrowed emission: */
    rel_vec3 spread_axis;      /* unit, world axes: the direction it emits along */
    double spread_tan, spread_norm; /* tan of half the spread; the power's normalisation */
} rel_mesh;

typedef struct rel_distant_light {
    char *name;
    rel_boost frame;       /* the light's frame: the boost by its velocity */
    rel_boost lab_from;    /* the boost by minus its velocity: light frame to lab */
    rel_vec3 axis;         /* unit direction towards the light, in its frame */
    double cos_half;       /* cosine of half the angular diameter */
    float radiance[3];     /* radiance of the disk */
} rel_distant_light;

struct rel_scene_s {
    rel_context_t ctx;
    rel_distant_light *distant;
    uint32_t distant_count, distant_capacity;
    rel_image *images;
    uint32_t image_count, image_capacity;
    rel_material *materials;
    uint32_t material_count, material_capacity;
    rel_program world;        /* the World's node program (register_count 0: none) */
    float *blackbody;         /* NULL, or the blackbody table (built with the first program
                                 that needs it): RGB per node */
    double *blackbody_log_norm; /* with it: ln of rel_blackbody_normalization per node */
    uint32_t world_color;     /* its colour's first register */
    rel_mesh *meshes;
    uint32_t mesh_count, mesh_capacity;
    uint64_t revision;        /* counts changes to the geometry: render-time structures
                                 built for an older revision are rebuilt */
    uint64_t placements;      /* counts meshes placed anew: their groups are rebuilt */
    struct rel_accel *accel;  /* the render-time structures (accel/groups.h), owned by that
                                 layer; the description never looks inside */
};

/* How a mesh that stands for a light emits (scene/light.c). */
typedef struct rel_emitter_profile {
    int one_sided;        /* emits only from the front */
    int camera_invisible; /* camera rays pass through it */
    int spot;             /* shaped by a cone: */
    double spot_axis[3];  /* object coordinates: the direction the spot shines */
    double spot_cos_half; /* cosine of half the cone angle */
    double spot_smooth;   /* (1 - spot_cos_half) times Blender's spot blend */
    int spot_scaled;      /* Cycles 4's cone: no cosine factor, stretched by spot_scale */
    double spot_scale[3]; /* the object's scale along its x, y, z (spot_scaled only) */
    double sphere_radius; /* > 0: the mesh stands for a sphere of this radius (see rel_mesh) */
    int rectangle;        /* the mesh is a rectangle light's two triangles */
    double spread;        /* 0, or an area light's spread in (0, pi): emission along the
                             object's -z narrowed (Cycles' soft-box grid) */
} rel_emitter_profile;

/* rel_scene_add_mesh for a mesh that emits as `profile` says (NULL: as any mesh). */
rel_result rel_scene_add_mesh_emitting(rel_scene_t scene, const rel_mesh_desc *desc,
                                       const rel_emitter_profile *profile,
                                       uint32_t *out_mesh_index);

/* Sets m->closed: whether the mesh is a dielectric's closed surface (a medium). */
void rel_mesh_find_closed(struct rel_scene_s *scene, rel_mesh *m);

/* Frees everything the description owns (not the render-time structures) and the scene. */
void rel_scene_free_description(rel_scene_t scene);

/* World-axes offset of an object-space point from the object's origin: linear * p. */
static inline rel_vec3 rel_mesh_offset(const rel_mesh *m, const float *p)
{
    return rel_v3(m->linear[0][0] * p[0] + m->linear[0][1] * p[1] + m->linear[0][2] * p[2],
                  m->linear[1][0] * p[0] + m->linear[1][1] * p[1] + m->linear[1][2] * p[2],
                  m->linear[2][0] * p[0] + m->linear[2][1] * p[1] + m->linear[2][2] * p[2]);
}

/* Whether the mesh's material turns (rel_scene_set_mesh_spin). */
static inline int rel_mesh_spins(const rel_mesh *m)
{
    return m->spin.x != 0.0 || m->spin.y != 0.0 || m->spin.z != 0.0;
}

/* An object-space normal in world axes (not normalised). */
static inline rel_vec3 rel_mesh_normal_to_world(const rel_mesh *m, rel_vec3 n)
{
    const double (*a)[3] = m->normal_matrix;
    return rel_v3(a[0][0] * n.x + a[0][1] * n.y + a[0][2] * n.z,
                  a[1][0] * n.x + a[1][1] * n.y + a[1][2] * n.z,
                  a[2][0] * n.x + a[2][1] * n.y + a[2][2] * n.z);
}

#endif
