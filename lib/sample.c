/*
 * sample.c -- trilinear reconstruction and the gradient magnitude, in voxel
 * index coordinates: kernel/sample.h's samplers, one per voxel type, behind
 * one switch on the type.  This is the scalar reference every other
 * sampler (SIMD, OpenCL) is tested against.
 */
#include "internal.h"
#include "kernel/sample.h"

SC_DEFINE_SAMPLER(u8, uint8_t)
SC_DEFINE_SAMPLER(u16, uint16_t)
SC_DEFINE_SAMPLER(i16, int16_t)
SC_DEFINE_SAMPLER(f32, float)

/* segcast_volume_create bounds each dimension by SEGCAST_MAX_DIM = 2^16. */
static inline void dims32(const segcast_volume *v, uint32_t d[3])
{
    for (int a = 0; a < 3; a++) d[a] = (uint32_t)v->dims[a];
}

float sc_sample_trilinear(const segcast_volume *v, double x, double y, double z)
{
    uint32_t d[3];
    dims32(v, d);
    switch (v->type) {
    case SEGCAST_UINT8: return sc_trilinear_u8(v->data, d, x, y, z);
    case SEGCAST_UINT16: return sc_trilinear_u16(v->data, d, x, y, z);
    case SEGCAST_INT16: return sc_trilinear_i16(v->data, d, x, y, z);
    case SEGCAST_FLOAT32: return sc_trilinear_f32(v->data, d, x, y, z);
    }
    return 0.0f; /* unreachable: segcast_volume_create admits only these types */
}

float sc_gradient_magnitude(const segcast_volume *v, double x, double y, double z)
{
    uint32_t d[3];
    dims32(v, d);
    switch (v->type) {
    case SEGCAST_UINT8: return sc_gradient_u8(v->data, d, x, y, z);
    case SEGCAST_UINT16: return sc_gradient_u16(v->data, d, x, y, z);
    case SEGCAST_INT16: return sc_gradient_i16(v->data, d, x, y, z);
    case SEGCAST_FLOAT32: return sc_gradient_f32(v->data, d, x, y, z);
    }
    return 0.0f;
}
