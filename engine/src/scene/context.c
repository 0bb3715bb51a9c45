/* Contexts, result strings and error reporting. */
#include "context.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *rel_result_string(rel_result code)
{
    switch (code) {
    case REL_OK: return "success";
    case REL_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case REL_ERROR_OUT_OF_MEMORY: return "out of memory";
    case REL_ERROR_SUPERLUMINAL: return "speed not below the speed of light";
    case REL_ERROR_NOT_FINITE: return "value is NaN or infinite";
    case REL_ERROR_BAD_INDEX: return "index out of range";
    case REL_ERROR_EMPTY_MESH: return "mesh has no vertices or no triangles";
    case REL_ERROR_BACKEND: return "ray-tracing backend failure";
    case REL_ERROR_IO: return "file input/output failure";
    case REL_ERROR_CANCELLED: return "cancelled";
    case REL_ERROR_UNSUPPORTED: return "not supported";
    }
    return "unknown result code";
}

rel_result rel_report(rel_context_t ctx, rel_result code, const char *fmt, ...)
{
    if (ctx && ctx->error_fn) {
        char msg[512];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        ctx->error_fn(ctx->error_user, code, msg);
    }
    return code;
}

rel_result rel_context_create(rel_error_fn error_fn, void *user, rel_context_t *out)
{
    if (!out)
        return REL_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    rel_context_t ctx = calloc(1, sizeof *ctx);
    if (!ctx) {
        if (error_fn)
            error_fn(user, REL_ERROR_OUT_OF_MEMORY, "out of memory creating a context");
        return REL_ERROR_OUT_OF_MEMORY;
    }
    ctx->error_fn = error_fn;
    ctx->error_user = user;
    char err[256];
    if (rel_bvh_device_create(&ctx->bvh_device, err, sizeof err) != 0) {
        rel_report(ctx, REL_ERROR_BACKEND, "%s", err);
        free(ctx);
        return REL_ERROR_BACKEND;
    }
    *out = ctx;
    return REL_OK;
}

void rel_context_destroy(rel_context_t ctx)
{
    if (!ctx)
        return;
    rel_bvh_device_destroy(ctx->bvh_device);
    free(ctx);
}

rel_result rel_desc_adopt(rel_context_t ctx, const char *what, void *local, size_t local_size,
                          const void *given)
{
    uint32_t size;
    memcpy(&size, given, sizeof size);
    if (size == 0)
        size = (uint32_t)local_size;
    if (size > local_size)
        return rel_report(ctx, REL_ERROR_UNSUPPORTED,
                          "%s: struct_size %u is larger than this library's %zu bytes (a caller "
                          "built against a newer header than library version %u.%u)",
                          what, size, local_size, REL_VERSION_MAJOR, REL_VERSION_MINOR);
    if (size < sizeof size)
        return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT, "%s: struct_size %u is too small",
                          what, size);
    memcpy(local, given, size);
    return REL_OK;
}
