/*
 * render.c -- `segcast render`: a volume, a transfer function and a camera
 * into an image (or a turntable of images).
 *
 * The camera is centred on the volume centre (the world position of the
 * box's centre: the volume's origin and direction applied to half its
 * extent) and looks along a named world axis (--look, default -y: from
 * the anterior side in the CLI's RAS world) with a named up (--up,
 * default +z), the standard anterior view;
 * --azimuth turns the view about the up axis and then --elevation about the
 * right axis (positive: the eye rises towards up).  Orthographic: the eye
 * sits one box diagonal from the centre (as segcast_camera_create_looking),
 * the view height is --view-height or the box diagonal, divided by --zoom.
 * Perspective: the eye sits where the same view height spans --fov at the
 * centre.
 */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define CLI_PI 3.14159265358979323846

static const char render_help[] =
"usage: segcast render IN -o OUT [OPTIONS]\n"
"       segcast render --phantom NAME [--phantom-size N] -o OUT [OPTIONS]\n"
"\n"
"IN is a NIfTI-1/2 (.nii, .nii.gz, .hdr) or NRRD file, raw data (--dims), or -\n"
"for stdin (the format found by its magic bytes).\n"
"\n"
"input:\n"
"  --phantom NAME      shepp-logan|marschner-lobb|noise instead of IN\n"
"  --phantom-size N    its voxels per side (default 256)\n"
CLI_VOLUME_OPTIONS_HELP
"output:\n"
"  -o, --output OUT    the image; - is stdout (default format png there)\n"
"  --format F          png (8-bit RGBA), png16, rgb (8-bit RGB over the\n"
"                      background), nrrd (float32 premultiplied RGBA);\n"
"                      default: by the extension (.png, .nrrd), else png\n"
"  --size WxH          pixels (default 512x512)\n"
"  --turntable N       N frames at azimuth + 0, 360/N, ... into OUT-000.EXT...\n"
"                      (each published as soon as it is written)\n"
"  --force             replace write-protected output files\n"
"  --stats             one JSON line of statistics per image on stderr\n"
"  --progress          a progress bar on stderr (default: on a terminal, for\n"
"                      renders that take over a second)\n"
"  --no-progress       no progress bar\n"
"method:\n"
"  --method M          trc|src|src-fixed (default src)\n"
"  -S, --similarity S  SRC similarity, data units (default 3)\n"
"  -M, --max-length M  SRC maximum segment length (default 3)\n"
"  -n, --fixed-length N  fixed SRC segment length (default 3)\n"
"  -G, --gradient-similarity G  SRC gradient criterion (default off)\n"
"  --representative R  last|first|mean (default last; src-fixed takes first)\n"
"  --step S            sample distance in voxels (default 0.5)\n"
"  --early-stop A      stop rays at opacity A in (0, 1] (default 1 - 2^-9 =\n"
"                      0.998046875: under half an 8-bit step; 1 = exact)\n"
"  --tolerance E|8bit  the largest error per RGB channel E >= 0 (8bit: 1/510);\n"
"                      segcast chooses step, segments and early stop (0:\n"
"                      exact TRC at --step); the method options are ignored\n"
"  --no-skip           no empty-space skipping\n"
"  --back-to-front     composite back to front (eq. 3, eq. 10; no early stop)\n"
"  --blend B           composite|mip|minip|average (default composite)\n"
"  --clip PX,PY,PZ,NX,NY,NZ  keep the side of the plane through P (world)\n"
"                      that the normal N points to; repeatable, up to 6\n"
"shading (Blinn-Phong, vtkVolumeProperty's parameters):\n"
"  --shade             gradient shading (default off)\n"
"  --ambient K         ambient coefficient (default 0.1)\n"
"  --diffuse K         diffuse coefficient (default 0.7)\n"
"  --specular K        specular coefficient (default 0.2)\n"
"  --specular-power P  specular exponent (default 10)\n"
"  --light DX,DY,DZ    a directional light travelling along D (world)\n"
"                      instead of the headlight\n"
"  --gradient-opacity  opacity times min(1, |gradient| / (TF range / 2))\n";

/* The rest of the help (one string would pass C99's 4095 characters). */
static const char render_help_view[] =
"camera:\n"
"  --look AXIS         view direction +x|-x|+y|-y|+z|-z in the RAS world\n"
"                      (default -y), or the side the view comes from:\n"
"                      anterior|posterior|left|right|superior|inferior\n"
"  --up AXIS           view up (default +z), or superior, anterior, ...\n"
"  --azimuth DEG       turn about the up axis (default 0)\n"
"  --elevation DEG     then about the right axis (default 0)\n"
"  --zoom F            magnify by F (default 1)\n"
"  --perspective       perspective projection (default orthographic)\n"
"  --fov DEG           perspective vertical field of view (default 30)\n"
"  --view-height MM    view height, world units (default: the box diagonal)\n"
"transfer function:\n"
"  --tf NAME|FILE      a preset (see segcast tf) or a file (text or ParaView\n"
"                      JSON); default mri-soft, or the phantom's preset\n"
"  --opacity FILE      opacity points from another file\n"
"  --tf-domain LO,HI   the value domain of the table\n"
"  --background R,G,B,A  straight colour in [0, 1] (default 0,0,0,0)\n"
"backend:\n"
"  --threads N         CPU threads, 0 = all cores (default 0)\n"
"  --backend B         cpu|opencl (default cpu)\n"
"  --isa I             auto|scalar|sse2|avx2|avx512 (default auto)\n"
"  --device STR        OpenCL device index or name substring\n"
"  --help              this text\n";

typedef struct render_opts {
    const char *input, *output, *format_name, *phantom;
    unsigned long long phantom_size;
    cli_read_opts read;
    int raw;
    segcast_settings settings;
    uint32_t width, height;
    const char *look, *up;
    double azimuth, elevation, zoom, fov, view_height;
    int perspective;
    const char *tf, *opacity;
    double domain[2];
    int have_domain;
    double background[4];
    int stats;
    unsigned out_flags;
    int progress;       /* -1 --no-progress, 0 automatic, 1 --progress */
    unsigned long long turntable;
    const char *device;
} render_opts;

static int parse_size(const char *text, uint32_t *w, uint32_t *h)
{
    const char *x = strchr(text, 'x');
    if (!x) return cli_usage("render", "--size: \"%s\": WxH expected", text);
    char part[32];
    size_t n = (size_t)(x - text);
    if (n == 0 || n >= sizeof part)
        return cli_usage("render", "--size: \"%s\": WxH expected", text);
    memcpy(part, text, n);
    part[n] = '\0';
    unsigned long long a, b;
    if (cli_uint("render", "--size", part, 1, SEGCAST_MAX_IMAGE_DIM, &a) ||
        cli_uint("render", "--size", x + 1, 1, SEGCAST_MAX_IMAGE_DIM, &b))
        return CLI_EXIT_USAGE;
    *w = (uint32_t)a;
    *h = (uint32_t)b;
    return 0;
}

static int parse_options(int argc, char **argv, render_opts *o)
{
    memset(o, 0, sizeof *o);
    cli_read_opts_default(&o->read);
    segcast_settings_default(&o->settings);
    o->phantom_size = 256;
    o->width = o->height = 512;
    o->look = "-y";
    o->up = "+z";
    o->zoom = 1.0;
    o->fov = 30.0;
    const char *representative = NULL; /* as given */

    cli_args a;
    cli_args_init(&a, "render", argc, argv);
    const char *opt, *operand, *v;
    while (cli_args_next(&a, &opt, &operand)) {
        if (operand) {
            if (o->input) return cli_usage("render", "\"%s\": one input only", operand);
            o->input = operand;
            continue;
        }
        int handled = cli_volume_option(&a, opt, &o->read, &o->raw);
        if (handled < 0) return CLI_EXIT_USAGE;
        if (handled) continue;
        unsigned long long u;
        segcast_settings *s = &o->settings;
#define VALUE() do { if (cli_args_value(&a, opt, &v)) return CLI_EXIT_USAGE; } while (0)
#define FLAG() do { if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE; } while (0)
#define IS(name) (strcmp(opt, name) == 0)
        if (IS("--help") || IS("-h")) {
            FLAG();
            fputs(render_help, stdout);
            fputs(render_help_view, stdout);
            return -1;
        } else if (IS("-o") || IS("--output")) {
            VALUE();
            o->output = v;
        } else if (IS("--format")) {
            VALUE();
            o->format_name = v;
        } else if (IS("--phantom")) {
            VALUE();
            o->phantom = v;
        } else if (IS("--phantom-size")) {
            VALUE();
            if (cli_uint("render", opt, v, 2, SEGCAST_MAX_PHANTOM_SIZE, &o->phantom_size))
                return 2;
        } else if (IS("--method")) {
            VALUE();
            if (strcmp(v, "trc") == 0) s->method = SEGCAST_TRC;
            else if (strcmp(v, "src") == 0) s->method = SEGCAST_SRC;
            else if (strcmp(v, "src-fixed") == 0) s->method = SEGCAST_SRC_FIXED;
            else return cli_usage("render", "--method: \"%s\": trc, src or src-fixed", v);
        } else if (IS("-S") || IS("--similarity")) {
            VALUE();
            if (cli_num("render", opt, v, 0, 1e30, &s->similarity)) return 2;
        } else if (IS("-M") || IS("--max-length")) {
            VALUE();
            if (cli_uint("render", opt, v, 1, UINT32_MAX, &u)) return 2;
            s->max_length = (uint32_t)u;
        } else if (IS("-n") || IS("--fixed-length")) {
            VALUE();
            if (cli_uint("render", opt, v, 1, UINT32_MAX, &u)) return 2;
            s->fixed_length = (uint32_t)u;
        } else if (IS("-G") || IS("--gradient-similarity")) {
            VALUE();
            if (cli_num("render", opt, v, 0, 1e30, &s->gradient_similarity)) return 2;
        } else if (IS("--representative")) {
            VALUE();
            representative = v;
            if (strcmp(v, "last") == 0) s->representative = SEGCAST_REP_LAST;
            else if (strcmp(v, "first") == 0) s->representative = SEGCAST_REP_FIRST;
            else if (strcmp(v, "mean") == 0) s->representative = SEGCAST_REP_MEAN;
            else return cli_usage("render", "--representative: \"%s\": last, first or mean", v);
        } else if (IS("--step")) {
            VALUE();
            if (cli_num("render", opt, v, SEGCAST_MIN_STEP, 1e6, &s->step)) return 2;
        } else if (IS("--early-stop")) {
            VALUE();
            if (cli_num("render", opt, v, 0, 1, &s->early_stop)) return 2;
            if (!(s->early_stop > 0))
                return cli_usage("render", "--early-stop: must be in (0, 1]");
        } else if (IS("--tolerance")) {
            VALUE();
            if (strcmp(v, "8bit") == 0) s->tolerance = SEGCAST_TOLERANCE_8BIT;
            else if (cli_num("render", opt, v, 0, 1e6, &s->tolerance)) return 2;
        } else if (IS("--no-skip")) {
            FLAG();
            s->empty_space_skipping = 0;
        } else if (IS("--back-to-front")) {
            FLAG();
            s->back_to_front = 1;
        } else if (IS("--blend")) {
            VALUE();
            static const char *const blends[] = {"composite", "mip", "minip", "average"};
            int found = 0;
            for (int i = 0; i < 4; i++)
                if (strcmp(v, blends[i]) == 0) {
                    s->blend = (segcast_blend)i;
                    found = 1;
                }
            if (!found)
                return cli_usage("render", "--blend: \"%s\": composite, mip, minip or average",
                                 v);
        } else if (IS("--clip")) {
            VALUE();
            if (s->clip_plane_count >= SEGCAST_MAX_CLIP_PLANES)
                return cli_usage("render", "--clip: at most %u planes",
                                 SEGCAST_MAX_CLIP_PLANES);
            double *plane = s->clip_planes[s->clip_plane_count];
            if (cli_num_list("render", opt, v, 6, -1e30, 1e30, plane)) return 2;
            if (plane[3] == 0 && plane[4] == 0 && plane[5] == 0)
                return cli_usage("render", "--clip: \"%s\": the normal NX,NY,NZ must not be "
                                 "zero", v);
            s->clip_plane_count++;
        } else if (IS("--shade")) {
            FLAG();
            s->shade = 1;
        } else if (IS("--ambient") || IS("--diffuse") || IS("--specular") ||
                   IS("--specular-power")) {
            VALUE();
            double *k = IS("--ambient") ? &s->ambient : IS("--diffuse") ? &s->diffuse
                      : IS("--specular") ? &s->specular : &s->specular_power;
            if (cli_num("render", opt, v, 0, 1e6, k)) return 2;
        } else if (IS("--light")) {
            VALUE();
            if (cli_num_list("render", opt, v, 3, -1e30, 1e30, s->light)) return 2;
            if (s->light[0] == 0 && s->light[1] == 0 && s->light[2] == 0)
                return cli_usage("render", "--light: \"%s\": the direction must not be zero",
                                 v);
            s->light_directional = 1;
        } else if (IS("--gradient-opacity")) {
            FLAG();
            s->gradient_opacity = 1;
        } else if (IS("--size")) {
            VALUE();
            if (parse_size(v, &o->width, &o->height)) return 2;
        } else if (IS("--look")) {
            VALUE();
            o->look = v;
        } else if (IS("--up")) {
            VALUE();
            o->up = v;
        } else if (IS("--azimuth")) {
            VALUE();
            if (cli_num("render", opt, v, -1e6, 1e6, &o->azimuth)) return 2;
        } else if (IS("--elevation")) {
            VALUE();
            if (cli_num("render", opt, v, -1e6, 1e6, &o->elevation)) return 2;
        } else if (IS("--zoom")) {
            VALUE();
            if (cli_num("render", opt, v, 1e-6, 1e6, &o->zoom)) return 2;
        } else if (IS("--perspective")) {
            FLAG();
            o->perspective = 1;
        } else if (IS("--fov")) {
            VALUE();
            if (cli_num("render", opt, v, 1e-3, 179.0, &o->fov)) return 2;
        } else if (IS("--view-height")) {
            VALUE();
            if (cli_num("render", opt, v, 1e-12, 1e30, &o->view_height)) return 2;
            if (!(o->view_height > 0))
                return cli_usage("render", "--view-height: must be positive");
        } else if (IS("--tf")) {
            VALUE();
            o->tf = v;
        } else if (IS("--opacity")) {
            VALUE();
            o->opacity = v;
        } else if (IS("--tf-domain")) {
            VALUE();
            if (cli_num_list("render", opt, v, 2, -1e30, 1e30, o->domain)) return 2;
            if (!(o->domain[1] > o->domain[0]))
                return cli_usage("render", "--tf-domain: LO must be below HI");
            o->have_domain = 1;
        } else if (IS("--background")) {
            VALUE();
            if (cli_num_list("render", opt, v, 4, 0, 1, o->background)) return 2;
        } else if (IS("--threads")) {
            VALUE();
            if (cli_uint("render", opt, v, 0, SEGCAST_MAX_THREADS, &u)) return 2;
            s->threads = (uint32_t)u;
        } else if (IS("--backend")) {
            VALUE();
            if (strcmp(v, "cpu") == 0) s->backend = SEGCAST_BACKEND_CPU;
            else if (strcmp(v, "opencl") == 0) s->backend = SEGCAST_BACKEND_OPENCL;
            else return cli_usage("render", "--backend: \"%s\": cpu or opencl", v);
        } else if (IS("--isa")) {
            VALUE();
            int found = 0;
            for (int i = SEGCAST_ISA_AUTO; i <= SEGCAST_ISA_AVX512; i++)
                if (segcast_isa_name((segcast_isa)i) &&
                    strcmp(v, segcast_isa_name((segcast_isa)i)) == 0) {
                    s->isa = (segcast_isa)i;
                    found = 1;
                }
            if (!found)
                return cli_usage("render", "--isa: \"%s\": auto, scalar, sse2, avx2 or avx512", v);
        } else if (IS("--device")) {
            VALUE();
            o->device = v;
            s->opencl_device = v;
        } else if (IS("--stats")) {
            FLAG();
            o->stats = 1;
        } else if (IS("--force")) {
            FLAG();
            o->out_flags |= CLI_OUT_FORCE;
        } else if (IS("--progress")) {
            FLAG();
            o->progress = 1;
        } else if (IS("--no-progress")) {
            FLAG();
            o->progress = -1;
        } else if (IS("--turntable")) {
            VALUE();
            if (cli_uint("render", opt, v, 1, 100000, &o->turntable)) return 2;
        } else {
            return cli_usage("render", "unknown option %s", opt);
        }
#undef VALUE
#undef FLAG
#undef IS
    }
    if (cli_raw_check("render", o->raw)) return CLI_EXIT_USAGE;
    /* Fixed SRC takes the first sample of each segment (segcast.h): any
     * other representative would be ignored, so it is refused, and without
     * one the statistics name the one it takes. */
    if (o->settings.method == SEGCAST_SRC_FIXED) {
        if (representative && o->settings.representative != SEGCAST_REP_FIRST)
            return cli_usage("render", "--representative %s: --method src-fixed takes the "
                             "first sample of each segment: give first, or leave it out",
                             representative);
        o->settings.representative = SEGCAST_REP_FIRST;
    }
    if (o->settings.blend != SEGCAST_BLEND_COMPOSITE &&
        (o->settings.shade || o->settings.gradient_opacity || o->settings.back_to_front))
        return cli_usage("render", "--%s: applies to --blend composite only",
                         o->settings.shade ? "shade" : o->settings.gradient_opacity ?
                         "gradient-opacity" : "back-to-front");
    if (!o->input && !o->phantom)
        return cli_usage("render", "no input: give IN or --phantom NAME");
    if (o->input && o->phantom)
        return cli_usage("render", "give IN or --phantom, not both");
    if (o->phantom && o->raw)
        return cli_usage("render", "--phantom takes no raw-input options");
    if (!o->output) return cli_usage("render", "no output: give -o OUT");
    if (o->turntable && strcmp(o->output, "-") == 0)
        return cli_usage("render", "--turntable writes files: -o - does not work");
    return 0;
}

/* The patient-side names of the world (RAS) axes: --look names the side
 * the view comes from (anterior: the eye in front, looking along -y),
 * --up the direction that points up in the image (superior: +z). */
static const struct {
    const char *name, *look, *up;
} patient_axes[] = {
    {"anterior", "-y", "+y"}, {"posterior", "+y", "-y"}, {"left", "+x", "-x"},
    {"right", "-x", "+x"}, {"superior", "-z", "+z"}, {"inferior", "+z", "-z"},
};

/* "+x" -> (1, 0, 0) ...; a patient name as --look (is_look) or --up. */
static int parse_axis(const char *name, int is_look, double v[3])
{
    for (size_t i = 0; i < sizeof patient_axes / sizeof patient_axes[0]; i++)
        if (strcmp(name, patient_axes[i].name) == 0)
            name = is_look ? patient_axes[i].look : patient_axes[i].up;
    int sign = 1;
    const char *p = name;
    if (*p == '+') p++;
    else if (*p == '-') sign = -1, p++;
    if (p[0] < 'x' || p[0] > 'z' || p[1]) return -1;
    v[0] = v[1] = v[2] = 0.0;
    v[p[0] - 'x'] = sign;
    return 0;
}

static void cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The camera of one frame. */
static int make_camera(segcast_context *ctx, const segcast_volume *vol,
                       const render_opts *o, double azimuth, segcast_camera **out,
                       char *err, size_t errsize)
{
    size_t dims[3];
    double spacing[3], origin[3], dir[9];
    segcast_volume_info(vol, dims, spacing, NULL, NULL, NULL);
    segcast_volume_orientation(vol, origin, dir);
    double local[3], center[3], diag2 = 0.0;
    for (int a = 0; a < 3; a++) {
        double extent = (double)(dims[a] - 1) * spacing[a];
        local[a] = extent / 2;
        diag2 += extent * extent;
    }
    /* The box's centre in the world: origin + D * local (terms of zero
     * skipped, so that an unoriented volume's centre is exactly local). */
    for (int r = 0; r < 3; r++) {
        center[r] = origin[r];
        for (int c = 0; c < 3; c++)
            if (dir[3 * r + c] != 0.0) center[r] += dir[3 * r + c] * local[c];
    }
    /* A single voxel has no extent; any positive size frames it. */
    double diag = diag2 > 0 ? sqrt(diag2) : 1.0;
    double d[3], u[3], r[3];
    if (parse_axis(o->look, 1, d))
        return cli_set_err(err, errsize, "--look %s: +x, -x, +y, -y, +z, -z or anterior, "
                           "posterior, left, right, superior, inferior", o->look);
    if (parse_axis(o->up, 0, u))
        return cli_set_err(err, errsize, "--up %s: +x, -x, +y, -y, +z, -z or anterior, "
                           "posterior, left, right, superior, inferior", o->up);
    if (fabs(d[0] * u[0] + d[1] * u[1] + d[2] * u[2]) > 0.5)
        return cli_set_err(err, errsize, "--up %s: parallel to --look %s", o->up, o->look);
    cross(d, u, r);
    /* Azimuth about u: d' = cos d - sin r turns the eye (at -d) towards r. */
    double ca = cos(azimuth * CLI_PI / 180), sa = sin(azimuth * CLI_PI / 180);
    double ce = cos(o->elevation * CLI_PI / 180), se = sin(o->elevation * CLI_PI / 180);
    double d1[3], d2[3], u2[3];
    for (int a = 0; a < 3; a++) d1[a] = ca * d[a] - sa * r[a];
    /* Elevation about the right axis: the eye rises towards u. */
    for (int a = 0; a < 3; a++) {
        d2[a] = ce * d1[a] - se * u[a];
        u2[a] = se * d1[a] + ce * u[a];
    }
    double height = (o->view_height > 0 ? o->view_height : diag) / o->zoom;
    double dist = diag;
    if (o->perspective) dist = height / 2 / tan(o->fov * CLI_PI / 360);
    double eye[3];
    for (int a = 0; a < 3; a++) eye[a] = center[a] - dist * d2[a];
    segcast_status st = o->perspective
        ? segcast_camera_create_perspective(ctx, eye, center, u2, o->fov, out)
        : segcast_camera_create_orthographic(ctx, eye, center, u2, height, out);
    if (st != SEGCAST_OK)
        return cli_set_err(err, errsize, "camera: %s", segcast_last_error(ctx));
    return 0;
}

static const char *method_name(segcast_method m)
{
    return m == SEGCAST_TRC ? "trc" : m == SEGCAST_SRC ? "src" : "src-fixed";
}

static const char *rep_name(segcast_representative r)
{
    return r == SEGCAST_REP_FIRST ? "first" : r == SEGCAST_REP_MEAN ? "mean" : "last";
}

static void print_stats(const render_opts *o, const segcast_stats *st, long frame)
{
    const segcast_settings *s = &o->settings;
    FILE *f = stderr;
    fprintf(f, "{\"render_ms\": %.3f, \"setup_ms\": %.3f, \"rays\": %llu, "
               "\"samples\": %llu, \"gradient_samples\": %llu, "
               "\"skipped_samples\": %llu, \"tf_lookups\": %llu, "
               "\"composites\": %llu, \"terminated_rays\": %llu, ",
            st->render_ms, st->setup_ms, (unsigned long long)st->rays,
            (unsigned long long)st->samples, (unsigned long long)st->gradient_samples,
            (unsigned long long)st->skipped_samples, (unsigned long long)st->tf_lookups,
            (unsigned long long)st->composites, (unsigned long long)st->terminated_rays);
    fprintf(f, "\"method\": \"%s\", \"backend\": \"%s\", \"isa\": ",
            method_name(s->method), st->backend == SEGCAST_BACKEND_OPENCL ? "opencl" : "cpu");
    const char *isa = segcast_isa_name(st->isa);
    cli_json_string(f, isa ? isa : "unknown");
    fprintf(f, ", \"device\": ");
    char device[sizeof st->device + 1];
    memcpy(device, st->device, sizeof st->device);
    device[sizeof st->device] = '\0';
    cli_json_string(f, device);
    fprintf(f, ", \"threads\": %u, \"width\": %u, \"height\": %u, \"step\": %.17g, "
               "\"S\": %.17g, \"M\": %u, \"n\": %u, \"G\": %.17g, "
               "\"representative\": \"%s\", \"early_stop\": %.17g, "
               "\"empty_space_skipping\": %s",
            (unsigned)st->threads, (unsigned)o->width, (unsigned)o->height, st->step,
            s->similarity, (unsigned)s->max_length, (unsigned)s->fixed_length,
            s->gradient_similarity, rep_name(s->representative), s->early_stop,
            s->empty_space_skipping ? "true" : "false");
    static const char *const blends[] = {"composite", "mip", "minip", "average"};
    fprintf(f, ", \"shade\": %s, \"blend\": \"%s\", \"back_to_front\": %s, "
               "\"clip_planes\": %u",
            s->shade ? "true" : "false", blends[s->blend], s->back_to_front ? "true" : "false",
            (unsigned)s->clip_plane_count);
    /* What the tolerance mode chose (segcast.h, "Tolerance mode"); "step"
     * above is the step the render used. */
    fprintf(f, ", \"tolerance\": %.17g, \"termination\": %.17g, \"brick_segments\": %llu, "
               "\"coarse_segments\": %llu, \"estimated_error\": %.6g",
            st->tolerance, st->termination, (unsigned long long)st->brick_segments,
            (unsigned long long)st->coarse_segments, st->estimated_error);
    if (frame >= 0) fprintf(f, ", \"frame\": %ld", frame);
    fprintf(f, "}\n");
    fflush(f);
}

/* out.png -> out-007.png (the number before the extension). */
static char *frame_name(const char *path, unsigned long long frame,
                        unsigned long long frames)
{
    int digits = 3; /* frames <= 100000: at most 5 */
    for (unsigned long long n = frames - 1; n >= 1000 && digits < 20; n /= 10) digits++;
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    if (!dot || dot == base) dot = path + strlen(path);
    size_t stem = (size_t)(dot - path);
    char number[32];
    number[0] = '-';
    number[digits + 1] = '\0';
    for (int i = digits; i >= 1; i--, frame /= 10) number[i] = (char)('0' + frame % 10);
    size_t size = strlen(path) + strlen(number) + 1;
    char *name = malloc(size);
    if (!name) return NULL;
    memcpy(name, path, stem);
    strcpy(name + stem, number);
    strcat(name, dot);
    return name;
}

/* The camera frames the volume's box: its diagonal, squared on the way,
 * must be a finite, normal number.  Say so in terms of what the user gave
 * (the spacing, the dims) rather than as an "eye" the camera refuses. */
#define FRAMEABLE_MIN 1e-100
#define FRAMEABLE_MAX 1e100
static int check_extent(const segcast_volume *vol, char *err, size_t errsize)
{
    size_t dims[3];
    double spacing[3], extent[3], largest = 0.0;
    segcast_volume_info(vol, dims, spacing, NULL, NULL, NULL);
    for (int a = 0; a < 3; a++) {
        extent[a] = (double)(dims[a] - 1) * spacing[a];
        if (extent[a] > largest) largest = extent[a];
    }
    /* A single voxel (no extent) is framed with any size: see make_camera. */
    if (largest > FRAMEABLE_MAX || (largest > 0.0 && largest < FRAMEABLE_MIN))
        return cli_set_err(err, errsize,
                           "spacing %g,%g,%g on %zux%zux%zu voxels spans %g x %g x %g: "
                           "out of range (the volume's box must measure between %g "
                           "and %g world units to be framed)",
                           spacing[0], spacing[1], spacing[2], dims[0], dims[1], dims[2],
                           extent[0], extent[1], extent[2], FRAMEABLE_MIN, FRAMEABLE_MAX);
    return 0;
}

/* The volume to render: a phantom (its voxels borrowed) or a file (the
 * reader's buffer borrowed).  *keep is freed after the context. */
static int load_input(segcast_context *ctx, render_opts *o, segcast_volume **vol,
                      cli_volume_keep *keep)
{
    char err[2048];
    memset(keep, 0, sizeof *keep);
    if (!o->phantom) {
        if (cli_load_volume_borrowing(ctx, o->input, &o->read, o->raw, vol, NULL, keep,
                                      err, sizeof err)) {
            cli_error_msg(err);
            return -1;
        }
        return 0;
    }
    size_t n = (size_t)o->phantom_size, bytes = n * n * n;
    uint8_t *data = malloc(bytes);
    if (!data) {
        cli_error("render", "--phantom: out of memory for %zu bytes", bytes);
        return -1;
    }
    size_t dims[3] = {n, n, n};
    double spacing[3] = {1, 1, 1};
    if (segcast_phantom(ctx, o->phantom, n, data, bytes) != SEGCAST_OK ||
        segcast_volume_create(ctx, data, SEGCAST_UINT8, dims, spacing,
                              SEGCAST_VOLUME_BORROW, vol) != SEGCAST_OK) {
        cli_error("--phantom", "%s", segcast_last_error(ctx));
        free(data);
        *vol = NULL;
        return -1;
    }
    keep->memory = data;
    return 0;
}

/* The library's progress callback: draws the bar and cancels the render
 * once SIGINT or SIGTERM came (interrupt.c defers them meanwhile). */
static int on_render_progress(void *user, double fraction)
{
    cli_progress_update(user, fraction);
    return cli_interrupted() != 0;
}

/* Every output name, checked before the first render: a turntable that
 * would fail at frame 7 fails before frame 0. */
static int check_outputs(const render_opts *o, unsigned long long frames, int numbered)
{
    char err[2048];
    for (unsigned long long i = 0; i < (numbered ? frames : 1); i++) {
        char *name = numbered ? frame_name(o->output, i, frames) : NULL;
        if (numbered && !name) {
            cli_error("render", "out of memory");
            return -1;
        }
        int bad = cli_out_check(name ? name : o->output, o->out_flags, err, sizeof err);
        free(name);
        if (bad) {
            cli_error_msg(err);
            return -1;
        }
    }
    return 0;
}

/* Writes one image: into `stream` (a turntable's device or FIFO, open for
 * all its frames: closing it between frames would end the reader's input)
 * and flushed, or to its own name: a temporary file published by rename,
 * or a device, FIFO or stdout directly. */
static int write_frame(const render_opts *o, cli_image_format format, const char *name,
                       cli_out *stream, const float *rgba, cli_progress *bar)
{
    char err[2048], werr[512];
    cli_out own, *out = stream ? stream : &own;
    int rc = -1;
    if (!stream && cli_out_open(&own, name, o->out_flags, err, sizeof err)) goto fail;
    if (cli_write_image_stream(out->f, format, rgba, o->width, o->height, werr,
                               sizeof werr)) {
        cli_set_err(err, sizeof err, "%s: %s", cli_out_name(out), werr);
        goto fail;
    }
    if (stream) {
        if (fflush(stream->f) != 0) {
            cli_set_err(err, sizeof err, "%s: write failed: %s", cli_out_name(stream),
                        strerror(errno));
            goto fail;
        }
    } else if (cli_out_close(&own, err, sizeof err) ||
               cli_out_publish(&own, err, sizeof err)) {
        goto fail;
    }
    rc = 0;
fail:
    if (rc) {
        cli_progress_clear(bar);
        cli_error_msg(err);
    }
    if (!stream) cli_out_discard(&own);
    return rc;
}

int cmd_render(int argc, char **argv)
{
    render_opts o;
    int rc = parse_options(argc, argv, &o);
    if (rc < 0) return 0; /* --help */
    if (rc) return rc;

    cli_image_format format;
    if (o.format_name) {
        if (cli_image_format_parse(o.format_name, &format))
            return cli_usage("render", "--format: \"%s\": png, png16, rgb or nrrd",
                             o.format_name);
    } else if (cli_image_format_of_path(o.output, &format)) {
        return cli_usage("render", "-o %s: unknown extension; use .png, .nrrd or "
                         "--format", o.output);
    }

    if (strcmp(o.output, "-") == 0 && isatty(1)) {
        cli_error("render", "stdout is a terminal: give -o OUT or a pipe");
        return CLI_EXIT_FAILURE;
    }
    unsigned long long frames = o.turntable ? o.turntable : 1;
    /* A turntable into a device or FIFO (/dev/null for timing, a pipe to
     * a video encoder) writes every frame there, one after the other. */
    int numbered = o.turntable && !cli_out_is_direct(o.output);
    if (check_outputs(&o, frames, numbered)) return CLI_EXIT_FAILURE;
    cli_interrupt_install();
    cli_out stream;
    memset(&stream, 0, sizeof stream);
    int streaming = o.turntable && !numbered;

    segcast_context *ctx = NULL;
    segcast_volume *vol = NULL;
    cli_volume_keep keep = {NULL};
    segcast_tf *tf = NULL;
    segcast_camera *cam = NULL;
    float *rgba = NULL;
    cli_progress bar;
    cli_progress_init(&bar, o.progress, frames);
    char err[2048];
    rc = CLI_EXIT_FAILURE;

    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("render", "cannot create a segcast context");
        return CLI_EXIT_FAILURE;
    }
    if (load_input(ctx, &o, &vol, &keep)) goto done;
    if (check_extent(vol, err, sizeof err)) {
        cli_error("render", "%s", err);
        goto done;
    }

    const char *tf_name = o.tf ? o.tf : o.phantom ? o.phantom : "mri-soft";
    double data_range[2];
    segcast_volume_info(vol, NULL, NULL, NULL, &data_range[0], &data_range[1]);
    if (cli_load_tf(ctx, tf_name, o.opacity, o.have_domain ? o.domain : NULL,
                    data_range, &tf, err, sizeof err)) {
        cli_error_msg(err);
        goto done;
    }
    /* --background is straight colour; the library wants it premultiplied. */
    for (int c = 0; c < 3; c++)
        o.settings.background[c] = (float)(o.background[c] * o.background[3]);
    o.settings.background[3] = (float)o.background[3];

    size_t floats = 4 * (size_t)o.width * (size_t)o.height;
    rgba = malloc(floats * sizeof *rgba);
    if (!rgba) {
        cli_error("render", "out of memory for a %ux%u image", (unsigned)o.width,
                  (unsigned)o.height);
        goto done;
    }
    /* Frame by frame: each frame is published as soon as it is written and
     * never removed again, so a failure or a signal at frame k leaves
     * frames 0..k-1 new and every other file as it was. */
    if (streaming && cli_out_open(&stream, o.output, o.out_flags, err, sizeof err)) {
        cli_error_msg(err);
        goto done;
    }
    cli_progress_update(&bar, 0.0); /* --progress: the bar from the start */
    for (unsigned long long i = 0; i < frames; i++) {
        double azimuth = o.azimuth + (double)i * 360.0 / (double)frames;
        if (make_camera(ctx, vol, &o, azimuth, &cam, err, sizeof err)) {
            cli_progress_clear(&bar);
            cli_error_msg(err);
            goto done;
        }
        segcast_stats stats = SEGCAST_STATS_INIT;
        o.settings.progress = on_render_progress;
        o.settings.progress_user = &bar;
        cli_interrupt_defer(1);
        segcast_status st = segcast_render(ctx, vol, tf, cam, &o.settings, o.width,
                                           o.height, rgba, floats, &stats);
        cli_interrupt_defer(0);
        segcast_camera_destroy(cam);
        cam = NULL;
        if (cli_interrupted()) goto done; /* cancelled: cleaned up, then die */
        if (st != SEGCAST_OK) {
            cli_progress_clear(&bar);
            cli_error("render", "%s", segcast_last_error(ctx));
            goto done;
        }
        char *name = numbered ? frame_name(o.output, i, frames) : NULL;
        if (numbered && !name) {
            cli_progress_clear(&bar);
            cli_error("render", "out of memory");
            goto done;
        }
        int bad = write_frame(&o, format, name ? name : o.output,
                              streaming ? &stream : NULL, rgba, &bar);
        free(name);
        if (bad) goto done;
        if (o.stats) {
            cli_progress_clear(&bar);
            print_stats(&o, &stats, o.turntable ? (long)i : -1);
        }
        cli_progress_next_frame(&bar);
    }
    if (streaming && cli_out_close(&stream, err, sizeof err)) {
        cli_progress_clear(&bar);
        cli_error_msg(err);
        goto done;
    }
    rc = 0;
done:
    if (streaming) cli_out_discard(&stream);
    cli_progress_clear(&bar);
    free(rgba);
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(vol);
    segcast_context_destroy(ctx);
    cli_volume_keep_free(&keep);
    cli_interrupt_die();
    return rc;
}
