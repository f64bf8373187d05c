/* Embree 4 single rays from C, for benchmarks/packets.py (not part of readkit): what embreex does,
   without its Python-side set-up and output arrays. The 16-ray packets the benchmark compares them
   with are readkit's own (reference_shading/_embree_packets.c, through reference_shading.packets).

   This file declares the few Embree 4 types and functions it needs (no headers ship with embreex;
   these follow embree4/rtcore_*.h of 4.x, with spare room after the hit struct for the optional
   instPrimID fields), builds its own scene from the same float32 vertices and faces (robust, as
   embreex builds its own) and casts the rays one at a time. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct RTCDeviceTy *RTCDevice;
typedef struct RTCSceneTy *RTCScene;
typedef struct RTCGeometryTy *RTCGeometry;

RTCDevice rtcNewDevice(const char *config);
RTCScene rtcNewScene(RTCDevice device);
RTCGeometry rtcNewGeometry(RTCDevice device, int type);
void *rtcSetNewGeometryBuffer(RTCGeometry g, int type, unsigned slot, int format, size_t stride, size_t count);
void rtcCommitGeometry(RTCGeometry g);
unsigned rtcAttachGeometry(RTCScene s, RTCGeometry g);
void rtcReleaseGeometry(RTCGeometry g);
void rtcCommitScene(RTCScene s);
void rtcSetSceneFlags(RTCScene s, int flags);

#define GEOMETRY_TRIANGLE 0
#define BUFFER_INDEX 0
#define BUFFER_VERTEX 1
#define FORMAT_UINT3 0x5003
#define FORMAT_FLOAT3 0x9003
#define INVALID 0xFFFFFFFFu

typedef struct __attribute__((aligned(16))) {
    float org_x, org_y, org_z, tnear, dir_x, dir_y, dir_z, time, tfar;
    unsigned mask, id, flags;
} Ray1;
typedef struct __attribute__((aligned(16))) {
    float ng_x, ng_y, ng_z, u, v;
    unsigned prim, geom, inst[1], spare[4];
} Hit1;
typedef struct __attribute__((aligned(16))) { Ray1 ray; Hit1 hit; } RayHit1;

void rtcIntersect1(RTCScene s, RayHit1 *rayhit, void *args);
void rtcOccluded1(RTCScene s, Ray1 *ray, void *args);

static RTCDevice device;

void *pk_scene(const float *v, long nv, const int *f, long nf) {
    if (!device) device = rtcNewDevice(NULL);
    if (!device) return NULL;
    RTCScene s = rtcNewScene(device);
    rtcSetSceneFlags(s, 1 << 2);              /* RTC_SCENE_FLAG_ROBUST, as embreex sets it */
    RTCGeometry g = rtcNewGeometry(device, GEOMETRY_TRIANGLE);
    float *vb = rtcSetNewGeometryBuffer(g, BUFFER_VERTEX, 0, FORMAT_FLOAT3, 3 * sizeof(float), nv);
    unsigned *ib = rtcSetNewGeometryBuffer(g, BUFFER_INDEX, 0, FORMAT_UINT3, 3 * sizeof(unsigned), nf);
    memcpy(vb, v, 3 * sizeof(float) * nv);
    memcpy(ib, f, 3 * sizeof(unsigned) * nf);
    rtcCommitGeometry(g);
    rtcAttachGeometry(s, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(s);
    return s;
}

/* closest hits, one ray at a time: prim (-1 on a miss), t, u, v */
void pk_intersect1(void *scene, long n, const float *o, const float *d, int *prim, float *t, float *u, float *v) {
    RayHit1 rh;
    for (long i = 0; i < n; i++) {
        memset(&rh, 0, sizeof rh);
        rh.ray.org_x = o[3 * i]; rh.ray.org_y = o[3 * i + 1]; rh.ray.org_z = o[3 * i + 2];
        rh.ray.dir_x = d[3 * i]; rh.ray.dir_y = d[3 * i + 1]; rh.ray.dir_z = d[3 * i + 2];
        rh.ray.tfar = INFINITY; rh.ray.mask = INVALID;
        rh.hit.geom = INVALID; rh.hit.prim = INVALID;
        rtcIntersect1((RTCScene)scene, &rh, NULL);
        int h = rh.hit.geom != INVALID;
        prim[i] = h ? (int)rh.hit.prim : -1;
        t[i] = h ? rh.ray.tfar : INFINITY;
        u[i] = rh.hit.u; v[i] = rh.hit.v;
    }
}

/* occlusion within (0, tmax): 1 blocked, 0 clear; one ray at a time */
void pk_occluded1(void *scene, long n, const float *o, const float *d, const float *tmax, uint8_t *out) {
    Ray1 r;
    for (long i = 0; i < n; i++) {
        memset(&r, 0, sizeof r);
        r.org_x = o[3 * i]; r.org_y = o[3 * i + 1]; r.org_z = o[3 * i + 2];
        r.dir_x = d[3 * i]; r.dir_y = d[3 * i + 1]; r.dir_z = d[3 * i + 2];
        r.tfar = tmax[i]; r.mask = INVALID;
        rtcOccluded1((RTCScene)scene, &r, NULL);
        out[i] = r.tfar < 0.0f;                 /* Embree sets tfar = -inf on an occluded ray */
    }
}
