/* Embree 3 behind the rel_bvh interface. */
#include "bvh.h"

#include <embree3/rtcore.h>
#include <stdbool.h>
#include <stdio.h>
#include <sys/types.h>
#include <stdlib.h>
#include <string.h>

struct rel_bvh_device {
    RTCDevice device;
};

/* What Embree holds now in this process, as its memory monitor reports it. Static, so that
 * every access is atomic (Embree calls the monitor from TBB's worker threads, whose
 * synchronisation ThreadSanitizer cannot see: a counter zeroed by calloc would look raced). */
static _Atomic long long backend_bytes;

/* Embree's memory monitor: every allocation and release, counted; never refused. */
static bool count_bytes(void *user, ssize_t bytes, bool post)
{
    (void)user;
    (void)post;
    backend_bytes += (long long)bytes;
    return true;
}

size_t rel_bvh_process_bytes(void)
{
    long long b = backend_bytes;
    return b > 0 ? (size_t)b : 0;
}

struct rel_bvh {
    RTCDevice device;
    RTCScene scene;
    unsigned set_count;
};

static void fail(char *err, size_t err_size, const char *what, RTCDevice device)
{
    enum RTCError code = device ? rtcGetDeviceError(device) : RTC_ERROR_UNKNOWN;
    snprintf(err, err_size, "Embree: %s failed (error %d)", what, (int)code);
}

int rel_bvh_device_create(rel_bvh_device **out, char *err, size_t err_size)
{
    *out = NULL;
    rel_bvh_device *dev = calloc(1, sizeof *dev);
    if (!dev) {
        snprintf(err, err_size, "out of memory creating the ray-tracing device");
        return -1;
    }
    /* Embree's own verbose output stays off; errors are read back with rtcGetDeviceError. */
    dev->device = rtcNewDevice("verbose=0");
    if (!dev->device) {
        fail(err, err_size, "rtcNewDevice", NULL);
        free(dev);
        return -1;
    }
    rtcSetDeviceMemoryMonitorFunction(dev->device, count_bytes, NULL);
    *out = dev;
    return 0;
}

void rel_bvh_device_destroy(rel_bvh_device *dev)
{
    if (!dev)
        return;
    rtcReleaseDevice(dev->device);
    free(dev);
}

int rel_bvh_create(rel_bvh_device *dev, rel_bvh **out, char *err, size_t err_size)
{
    *out = NULL;
    rel_bvh *bvh = calloc(1, sizeof *bvh);
    if (!bvh) {
        snprintf(err, err_size, "out of memory creating an acceleration structure");
        return -1;
    }
    bvh->device = dev->device;
    bvh->scene = rtcNewScene(dev->device);
    if (!bvh->scene) {
        fail(err, err_size, "rtcNewScene", dev->device);
        free(bvh);
        return -1;
    }
    /* Robust traversal: hits on shared edges and vertices must not leak through cracks. */
    rtcSetSceneFlags(bvh->scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(bvh->scene, RTC_BUILD_QUALITY_HIGH);
    *out = bvh;
    return 0;
}

void rel_bvh_destroy(rel_bvh *bvh)
{
    if (!bvh)
        return;
    rtcReleaseScene(bvh->scene);
    free(bvh);
}

int rel_bvh_add_triangles(rel_bvh *bvh, const float *xyz, size_t vertex_count,
                          const uint32_t *indices, size_t triangle_count, char *err,
                          size_t err_size)
{
    RTCGeometry geom = rtcNewGeometry(bvh->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!geom) {
        fail(err, err_size, "rtcNewGeometry", bvh->device);
        return -1;
    }
    /* An Embree-allocated vertex buffer carries the padding its SIMD loads need past the last
     * vertex; the indices are the caller's own, shared (index buffers need no padding). */
    float *v = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                       3 * sizeof(float), vertex_count);
    if (!v) {
        fail(err, err_size, "rtcSetNewGeometryBuffer", bvh->device);
        rtcReleaseGeometry(geom);
        return -1;
    }
    memcpy(v, xyz, vertex_count * 3 * sizeof(float));
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices, 0,
                               3 * sizeof(unsigned), triangle_count);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(bvh->scene, geom, bvh->set_count);
    bvh->set_count++;
    rtcReleaseGeometry(geom);
    if (rtcGetDeviceError(bvh->device) != RTC_ERROR_NONE) {
        snprintf(err, err_size, "Embree: adding %zu triangles failed", triangle_count);
        return -1;
    }
    return 0;
}

int rel_bvh_add_instance(rel_bvh *bvh, const rel_bvh *proto, const float xfm[12], char *err,
                         size_t err_size)
{
    RTCGeometry geom = rtcNewGeometry(bvh->device, RTC_GEOMETRY_TYPE_INSTANCE);
    if (!geom) {
        fail(err, err_size, "rtcNewGeometry", bvh->device);
        return -1;
    }
    rtcSetGeometryInstancedScene(geom, proto->scene);
    /* Embree's 3x4 layout is column-major: the three columns of the linear part, then the
     * translation. */
    float cols[12];
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 3; r++)
            cols[3 * c + r] = xfm[4 * r + c];
    rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, cols);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(bvh->scene, geom, bvh->set_count);
    bvh->set_count++;
    rtcReleaseGeometry(geom);
    if (rtcGetDeviceError(bvh->device) != RTC_ERROR_NONE) {
        snprintf(err, err_size, "Embree: adding an instance failed");
        return -1;
    }
    return 0;
}

int rel_bvh_commit(rel_bvh *bvh, char *err, size_t err_size)
{
    rtcCommitScene(bvh->scene);
    if (rtcGetDeviceError(bvh->device) != RTC_ERROR_NONE) {
        fail(err, err_size, "rtcCommitScene", bvh->device);
        return -1;
    }
    return 0;
}

int rel_bvh_intersect(const rel_bvh *bvh, const float org[3], const float dir[3], float tnear,
                      float tfar, rel_bvh_hit *hit)
{
    struct RTCIntersectContext ctx;
    struct RTCRayHit rh;
    rtcInitIntersectContext(&ctx);
    rh.ray.org_x = org[0];
    rh.ray.org_y = org[1];
    rh.ray.org_z = org[2];
    rh.ray.dir_x = dir[0];
    rh.ray.dir_y = dir[1];
    rh.ray.dir_z = dir[2];
    rh.ray.tnear = tnear;
    rh.ray.tfar = tfar;
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(bvh->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        return 0;
    hit->t = rh.ray.tfar;
    hit->u = rh.hit.u;
    hit->v = rh.hit.v;
    /* A hit inside an instance names the instance (its set here) and the triangle within the
     * instanced structure's one set. */
    hit->set = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0] : rh.hit.geomID;
    hit->prim = rh.hit.primID;
    return 1;
}
