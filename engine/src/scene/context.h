/* The context: error reporting and the backend device shared by its scenes. */
#ifndef REL_API_CONTEXT_H
#define REL_API_CONTEXT_H

#include "relativistic.h"
#include "../backend/bvh.h"

struct rel_context_s {
    rel_error_fn error_fn;
    void *error_user;
    rel_bvh_device *bvh_device;
};

/* Formats a message, passes it to the context's error callback and returns code. */
rel_result rel_report(rel_context_t ctx, rel_result code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Copies a caller's descriptor `given` (its struct_size bytes, its first member; 0 means
 * `local_size`) over `local`, which holds the defaults, so that fields a caller built against an
 * older header lacks keep their defaults. Reports a descriptor larger than this library knows,
 * or one too small to hold its size, naming `what`. */
rel_result rel_desc_adopt(rel_context_t ctx, const char *what, void *local, size_t local_size,
                          const void *given);

#endif
