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

#endif
