/* Sessions, the scheduler and the HTTP/WebSocket handlers of rayd serve.
 * session/ */
#include "service.h"

#include <cjson/cJSON.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "color/aces.h"
#include "color/bloom.h"
#include "color/color.h"
#include "color/debugview.h"
#include "color/frame.h"
#include "color/hdrmeta.h"
#include "color/lut3d.h"
#include "color/upscale.h"
#include "core/colorspace.h"
#include "core/mem.h"
#include "core/pool.h"
#include "core/time.h"
#include "encode/encode.h"
#include "encode/framepack.h"
#include "net/ws_io.h"
#include "render/render.h"
#include "scene/accel.h"
#include "scene/features.h"
#include "scene/scene.h"
#include "scene/xform.h"
#include "session.h"

#define MAX_SESSIONS 64
#define MAX_SUBS 16
#define MAX_EDITS 64
#define LUT_SLOTS 4
#define HISTORY_N 512
#define HISTORY_DT 0.25
#define INTERACT_S 0.25 /* seconds after the last camera edit */
#define RD_INTERACT_SCALE (1.0 / 3) /* the interaction renderer's share of each side */
#define RD_TICK_PARTS 8             /* a full-size tick's slices */
#define ENCODE_TASKS 8              /* a frame's row slices on the pool */
#define TICK_RING 256               /* tick times the status summarises */
#define LOG_MAX 4096                /* edits a session record keeps */
#define STATUS_DT 1.0               /* seconds between status messages on a stream */

struct sub {
	struct rd_ws_conn *conn;
	enum rd_display display;
	enum rd_frame_format fmt;
	struct rd_framepack_params fp;
	struct rd_framepack_enc *enc;
	double interval, next_t;
	double next_status; /* when the stream's next status message is due */
	uint64_t seq, skipped;
	unsigned char *pix; /* encoded pixels, w * h * 8 */
};

struct lut_slot {
	int valid;
	enum rd_display display;
	unsigned gen; /* the session's disp_gen it was baked for */
	struct rd_lut3d lut;
};

/* An uploaded overlay (PUT .../overlay), decoded on a net worker and taken
 * by the scheduler as the internal "_overlay" edit. */
struct overlay_up {
	unsigned char *rgba; /* NULL: remove the overlay */
	int w, h;
};

struct session {
	int refs; /* the table's and each handler's in flight (service mu) */
	char id[17], token[33];
	pthread_mutex_t emu; /* the edit queue only: never held while rendering */
	int waiters;         /* handlers waiting for mu (atomic): the scheduler yields */
	pthread_mutex_t mu;  /* everything below */
	struct rd_scene *scene;
	struct rd_accel *accel;
	struct rd_renderer *r;
	struct rd_render_settings set;
	/* interaction: after a camera edit a renderer at a third of the width
	 * and height takes the ticks until input stops (INTERACT_S), its frames
	 * upscaled and flagged preview */
	struct rd_renderer *preview;
	double interact_until;
	float *pmean; /* its mean */
	float *smean; /* the main renderer's mean when it renders smaller */
	double exposure_stops;
	enum rd_display display;
	/* display effects (keep every sample): bloom on a copy of the mean,
	 * and a debug view sent instead of the image (RGBA8, sRGB) */
	float bloom, bloom_radius;
	int debug_view; /* RD_DEBUG_*: luminance or gamut */
	/* display settings beside the display name, kept with every sample:
	 * blue-fix strength, Y_MIN/Y_MAX of the tone-scale displays (0: the
	 * display's default), a remap to panel primaries; disp_gen counts
	 * their changes so LUTs baked for older ones are not used */
	double blue_fix, y_min, y_max;
	int remap;
	struct rd_primaries remap_to;
	unsigned disp_gen;
	/* HDR10 ST 2086 mastering metadata sent with HDR frames; each field
	 * 0 (or mdcv_prim_set 0) takes the display's default (its primaries,
	 * D65, Y_MAX, Y_MIN) */
	int mdcv_prim_set;
	struct rd_primaries mdcv_prim;
	double mdcv_max, mdcv_min;
	double last_cll, last_fall; /* of the last HDR frame sent (cd/m^2) */
	/* the SDR overlay (RGBA8 sRGB at the session's size) composited into
	 * every frame, UI white at overlay_nits; ov_ready an upload not yet
	 * taken */
	unsigned char *overlay;
	double overlay_nits;
	struct overlay_up *ov_ready;
	/* resolution scale: the renderer works at this fraction of each side
	 * and frames are upscaled to the session's size (1: off) */
	double res_scale;
	float *fx;      /* the bloomed copy */
	struct rd_bloom_scratch bloom_sc;
	int have_bloom_sc;
	int paused, target_spp;
	int weight; /* ticks a scheduler visit (1..16): weighted round-robin */
	double target_error;   /* relMSE estimate to stop at (0: none) */
	int adaptive;          /* with target_error: adaptive sampling (set.target_error) */
	double target_seconds; /* render seconds to stop at (0: none) */
	double last_error;     /* the estimate after the last tick */
	/* error-vs-time history for the viewer's plot: (render seconds, relMSE)
	 * every HISTORY_DT, the oldest half thinned when full */
	double hist_t[HISTORY_N], hist_e[HISTORY_N];
	int nhist;
	double next_hist;
	double created, render_s;
	uint64_t ticks;
	char *edits[MAX_EDITS];
	int nedits;
	uint64_t edit_seq; /* the last edit applied */
	uint64_t edit_seq_queued; /* emu: edits taken off the queue so far */
	struct rd_camera cam_snap; /* emu: the camera after the last edits, for checks */
	int cam_w, cam_h;          /* emu: the size after the last edits */
	/* geometry edits: built off the tick path (a net worker), swapped in
	 * by the scheduler. geo_mu serialises builds; geo_pos is the newest
	 * geometry (builder-owned); ready (emu) a built swap not yet taken */
	pthread_mutex_t geo_mu;
	float *geo_pos;
	struct geo_swap *ready;
	const struct rd_scene *scene_ro; /* for checks: names, kinds and counts never change */
	uint64_t resets;
	/* what the stream's events last said: resets, paused, target reached */
	uint64_t ev_resets;
	int ev_paused, ev_done;
	/* tick times (wall ms) of the last TICK_RING ticks, for the status */
	float tick_ms[TICK_RING];
	uint64_t nticks_timed;
	/* what the session is, to make it again (GET .../record; the
	 * checkpoint issue serialises this with the accumulation): the create
	 * request as given and every edit applied since, in order, a run of
	 * camera edits kept as one full camera edit */
	char *spec;
	char **log;
	size_t nlog, caplog;
	int log_truncated;
	float *mean;
	struct sub subs[MAX_SUBS];
	int nsubs;
	struct lut_slot luts[LUT_SLOTS];
	char error[256]; /* the last edit's error, for the status */
};

#define GEO_MOVES 8
struct geo_swap {
	float *positions;         /* the new vertex positions (taken by the scene) */
	struct rd_accel *accel;   /* their BVH */
	int nmoves;               /* the moves it holds (an untaken swap's too) */
	size_t object[GEO_MOVES];
	struct rd_xform x[GEO_MOVES];
};

struct rd_service {
	struct rd_service_config cfg;
	char scene_root[PATH_MAX];
	char web_root[PATH_MAX];
	struct rd_rtdevice *dev;
	struct rd_pool *pool;
	pthread_mutex_t mu;
	pthread_cond_t cv;
	struct session *sessions[MAX_SESSIONS];
	int n;
	int stop;
	pthread_t sched;
	uint64_t ticks_total, frames_total, drops_total;
};

/* --- sessions --- */

static void random_hex(char *out, size_t nhex)
{
	unsigned char b[32];
	int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
	size_t got = 0;
	if (fd >= 0) {
		ssize_t r = read(fd, b, (nhex + 1) / 2);
		got = r > 0 ? (size_t)r : 0;
		close(fd);
	}
	for (size_t i = got; i < (nhex + 1) / 2; i++) /* no urandom: time-seeded */
		b[i] = (unsigned char)(rand() ^ (int)(rd_time_now() * 1e9));
	for (size_t i = 0; i < nhex; i++)
		out[i] = "0123456789abcdef"[(b[i / 2] >> ((i & 1) * 4)) & 15];
	out[nhex] = '\0';
}

/* A handler's lock of se->mu: the scheduler, which takes it back to back,
 * yields while someone waits. */
static void lock_for_handler(struct session *se)
{
	__atomic_add_fetch(&se->waiters, 1, __ATOMIC_RELAXED);
	pthread_mutex_lock(&se->mu);
	__atomic_sub_fetch(&se->waiters, 1, __ATOMIC_RELAXED);
}

static void session_free(struct session *se)
{
	if (!se)
		return;
	for (int i = 0; i < se->nsubs; i++) {
		rd_ws_conn_close(se->subs[i].conn, 1001, "session deleted");
		rd_ws_conn_release(se->subs[i].conn);
		rd_framepack_enc_destroy(se->subs[i].enc);
		rd_free(se->subs[i].pix);
	}
	for (int i = 0; i < se->nedits; i++)
		rd_free(se->edits[i]);
	for (int i = 0; i < LUT_SLOTS; i++)
		if (se->luts[i].valid)
			rd_lut3d_release(&se->luts[i].lut);
	rd_renderer_destroy(se->r);
	rd_renderer_destroy(se->preview);
	rd_free(se->pmean);
	rd_free(se->smean);
	rd_free(se->spec);
	for (size_t i = 0; i < se->nlog; i++)
		rd_free(se->log[i]);
	rd_free(se->log);
	rd_free(se->overlay);
	if (se->ov_ready) {
		rd_free(se->ov_ready->rgba);
		rd_free(se->ov_ready);
	}
	rd_free(se->fx);
	if (se->have_bloom_sc)
		rd_bloom_scratch_release(&se->bloom_sc);
	rd_accel_release(se->accel);
	rd_scene_destroy(se->scene);
	rd_free(se->mean);
	pthread_mutex_destroy(&se->mu);
	pthread_mutex_destroy(&se->emu);
	pthread_mutex_destroy(&se->geo_mu);
	rd_free(se->geo_pos);
	if (se->ready) {
		rd_free(se->ready->positions);
		rd_accel_release(se->ready->accel);
		rd_free(se->ready);
	}
	rd_free(se);
}

static void session_put(struct rd_service *s, struct session *se)
{
	pthread_mutex_lock(&s->mu);
	int last = --se->refs == 0;
	pthread_mutex_unlock(&s->mu);
	if (last)
		session_free(se);
}

/* Whether a token given matches the expected one, in a time that does not
 * depend on where they first differ. */
static int token_eq(const char *given, const char *want)
{
	size_t n = strlen(want), g = strlen(given);
	unsigned char d = g != n;
	for (size_t i = 0; i < n; i++)
		d |= (unsigned char)(want[i] ^ (i < g ? given[i] : 0));
	return d == 0;
}

/* The session with this id whose token matches (a reference), or NULL
 * with the answer filled in. */
static struct session *session_get(struct rd_service *s, const char *id, const char *token,
				   struct rd_http_response *res)
{
	struct session *se = NULL;
	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < s->n; i++)
		if (strcmp(s->sessions[i]->id, id) == 0)
			se = s->sessions[i];
	int match = se && token_eq(token, se->token);
	if (match)
		se->refs++;
	pthread_mutex_unlock(&s->mu);
	if (!se) {
		rd_http_respond_error(res, 404, "session_not_found", "no session %s", id);
		return NULL;
	}
	if (!match) {
		rd_http_respond_error(res, token[0] ? 403 : 401, token[0] ? "bad_token" : "no_token",
				      "session %s needs its token (Authorization: Bearer, or ?token=)", id);
		return NULL;
	}
	return se;
}

/* Loads the scene a create request names: a builtin, a file under the
 * scene root (no escape by .. or symlinks), or an inline JSON object. */
static enum rd_status load_scene(struct rd_service *s, const cJSON *spec, struct rd_scene **out,
				 struct rd_error *err)
{
	if (cJSON_IsObject(spec)) {
		char *text = cJSON_PrintUnformatted(spec);
		if (!text)
			return rd_error_set(err, RD_ERR_NOMEM, "out of memory");
		enum rd_status st = rd_scene_parse_json(text, strlen(text), "scene", out, err);
		free(text);
		return st;
	}
	if (!cJSON_IsString(spec))
		return rd_error_set(err, RD_ERR_INPUT, "scene: a builtin name, a path or an object");
	const char *name = spec->valuestring;
	if (strncmp(name, "builtin:", 8) == 0)
		return rd_scene_load(name, out, err);
	if (!s->scene_root[0])
		return rd_error_set(err, RD_ERR_INPUT, "scene: %.200s: files are off (no --scene-root)",
				    name);
	char path[PATH_MAX * 2], real[PATH_MAX];
	if (name[0] == '/' || strstr(name, ".."))
		return rd_error_set(err, RD_ERR_INPUT, "scene: %.200s: must be a relative path under "
				    "the scene root, without ..", name);
	snprintf(path, sizeof(path), "%s/%s", s->scene_root, name);
	if (!realpath(path, real))
		return rd_error_set(err, RD_ERR_INPUT, "scene: %.200s: not found under the scene root",
				    name);
	size_t rl = strlen(s->scene_root);
	if (strncmp(real, s->scene_root, rl) != 0 || (real[rl] != '/' && real[rl] != '\0'))
		return rd_error_set(err, RD_ERR_INPUT, "scene: %.200s: leaves the scene root", name);
	return rd_scene_load_confined(real, s->scene_root, out, err);
}

static const char *status_code_name(enum rd_status st)
{
	switch (st) {
	case RD_ERR_NOMEM: return "out_of_memory";
	case RD_ERR_INPUT: return "bad_scene";
	case RD_ERR_IO: return "bad_scene"; /* a file the scene names is missing or unreadable */
	case RD_ERR_USAGE: return "bad_request";
	default: return "internal";
	}
}

/* --- edits (applied on the scheduler, between ticks) --- */

static int get_vec3(const cJSON *o, const char *k, rd_vec3 *v)
{
	const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, k);
	if (!a)
		return 0;
	if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != 3)
		return -1;
	float f[3];
	for (int i = 0; i < 3; i++) {
		const cJSON *e = cJSON_GetArrayItem(a, i);
		if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || fabs(e->valuedouble) > 1e7)
			return -1;
		f[i] = (float)e->valuedouble;
	}
	*v = rd_v3(f[0], f[1], f[2]);
	return 1;
}

/* A point in the scene file's coordinates: a rebased scene (far from the
 * origin) stores world - world_offset, subtracted here in double. 1 given,
 * 0 absent, -1 malformed. */
static int get_point(const cJSON *o, const char *k, const double off[3], rd_vec3 *v)
{
	const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, k);
	if (!a)
		return 0;
	if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != 3)
		return -1;
	double f[3];
	for (int i = 0; i < 3; i++) {
		const cJSON *e = cJSON_GetArrayItem(a, i);
		if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) ||
		    fabs(e->valuedouble - off[i]) > 1e7)
			return -1;
		f[i] = e->valuedouble - off[i];
	}
	*v = rd_v3((float)f[0], (float)f[1], (float)f[2]);
	return 1;
}

/* New renderers for `set` (the session's output size): the main one at
 * the resolution scale, the interaction one at a third of that when the
 * render is big enough to need it, and their buffers. The old ones stay on
 * failure (-1, err set). */
static int remake_renderers(struct session *se, const struct rd_render_settings *set,
			    double res_scale, struct rd_error *err)
{
	struct rd_render_settings rs = *set, ps;
	struct rd_renderer *nr = NULL, *np = NULL;
	float *smean = NULL, *pmean = NULL;
	rs.width = rd_upscale_size(set->width, res_scale);
	rs.height = rd_upscale_size(set->height, res_scale);
	ps = rs;
	ps.width = rd_upscale_size(rs.width, RD_INTERACT_SCALE);
	ps.height = rd_upscale_size(rs.height, RD_INTERACT_SCALE);
	int want_preview = (long)rs.width * rs.height >= 128L * 128;
	int scaled = rs.width != set->width || rs.height != set->height;
	if (rd_renderer_create(&nr, se->scene, se->accel, &rs, err) != RD_OK)
		goto fail;
	if (want_preview &&
	    (!(pmean = rd_malloc(3 * sizeof(float) * (size_t)ps.width * (size_t)ps.height)) ||
	     rd_renderer_create(&np, se->scene, se->accel, &ps, err) != RD_OK))
		goto fail;
	if (scaled && !(smean = rd_malloc(3 * sizeof(float) * (size_t)rs.width * (size_t)rs.height)))
		goto fail;
	rd_renderer_destroy(se->r);
	rd_renderer_destroy(se->preview);
	rd_free(se->pmean);
	rd_free(se->smean);
	se->r = nr;
	se->preview = np;
	se->pmean = pmean;
	se->smean = smean;
	se->set = *set;
	se->res_scale = res_scale;
	return 0;
fail:
	if (nr && ((want_preview && !pmean) || (scaled && !smean)))
		rd_error_set(err, RD_ERR_NOMEM, "out of memory for the renderers");
	rd_renderer_destroy(nr);
	rd_renderer_destroy(np);
	rd_free(pmean);
	rd_free(smean);
	return -1;
}

/* New renderers and buffers at w x h; the session's old ones stay on
 * failure. Subscribers get frames of the new size; an overlay of the old
 * size is dropped. */
static int resize(struct session *se, int w, int h)
{
	struct rd_render_settings set = se->set;
	struct rd_error err;
	size_t n = (size_t)w * (size_t)h;
	float *mean = rd_malloc(3 * sizeof(float) * n);
	unsigned char *pix[MAX_SUBS] = {0};
	set.width = w;
	set.height = h;
	int ok = mean != NULL;
	for (int i = 0; ok && i < se->nsubs; i++)
		ok = (pix[i] = rd_malloc(n * 8)) != NULL;
	if (!ok || remake_renderers(se, &set, se->res_scale, &err) != 0) {
		rd_free(mean);
		for (int i = 0; i < se->nsubs; i++)
			rd_free(pix[i]);
		return -1;
	}
	rd_free(se->mean);
	se->mean = mean;
	rd_free(se->fx);
	se->fx = NULL;
	rd_free(se->overlay);
	se->overlay = NULL;
	if (se->have_bloom_sc) {
		rd_bloom_scratch_release(&se->bloom_sc);
		se->have_bloom_sc = 0;
	}
	for (int i = 0; i < se->nsubs; i++) {
		rd_free(se->subs[i].pix);
		se->subs[i].pix = pix[i];
	}
	se->nhist = 0;
	se->render_s = 0;
	se->next_hist = 0;
	se->last_error = 0;
	se->resets++;
	return 0;
}

/* The transform of an object edit: "translate", "rotate" {"axis",
 * "degrees"}, "scale" (uniform) about "pivot" (default: dflt_pivot, the
 * object's bounds centre). 0, or -1 when malformed or empty. */
static int object_xform(const cJSON *j, const double off[3], rd_vec3 dflt_pivot,
			struct rd_xform *x)
{
	rd_vec3 t = rd_v3(0, 0, 0), axis = rd_v3(0, 0, 1), pivot = dflt_pivot;
	float deg = 0, k = 1;
	const cJSON *ro = cJSON_GetObjectItemCaseSensitive(j, "rotate");
	const cJSON *sc = cJSON_GetObjectItemCaseSensitive(j, "scale");
	int ht = get_vec3(j, "translate", &t), hp = get_point(j, "pivot", off, &pivot);
	if (ht < 0 || hp < 0 || (!ht && !ro && !sc))
		return -1;
	if (ro) {
		const cJSON *dg = cJSON_GetObjectItemCaseSensitive(ro, "degrees");
		if (!cJSON_IsObject(ro) || get_vec3(ro, "axis", &axis) != 1 || !cJSON_IsNumber(dg) ||
		    !(fabs(dg->valuedouble) <= 1e6))
			return -1;
		deg = (float)dg->valuedouble;
	}
	if (sc) {
		if (!cJSON_IsNumber(sc))
			return -1;
		k = (float)sc->valuedouble;
	}
	return rd_xform_make(x, t, axis, deg, k, pivot);
}

/* Primaries and white from {"primaries":[[x,y] x3],"white":[x,y]}: 1, or
 * -1 when malformed or degenerate (rd_color_npm). */
static int get_primaries(const cJSON *o, struct rd_primaries *p)
{
	const cJSON *pr = cJSON_GetObjectItemCaseSensitive(o, "primaries");
	const cJSON *wh = cJSON_GetObjectItemCaseSensitive(o, "white");
	double v[8];
	double m[3][3];
	if (!cJSON_IsArray(pr) || cJSON_GetArraySize(pr) != 3 || !cJSON_IsArray(wh) ||
	    cJSON_GetArraySize(wh) != 2)
		return -1;
	for (int i = 0; i < 4; i++) {
		const cJSON *xy = i < 3 ? cJSON_GetArrayItem(pr, i) : wh;
		if (!cJSON_IsArray(xy) || cJSON_GetArraySize(xy) != 2)
			return -1;
		for (int c = 0; c < 2; c++) {
			const cJSON *e = cJSON_GetArrayItem(xy, c);
			if (!cJSON_IsNumber(e) || !(e->valuedouble > -1 && e->valuedouble < 1))
				return -1;
			v[2 * i + c] = e->valuedouble;
		}
	}
	*p = (struct rd_primaries){v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
	return rd_color_npm(p, m) == 0 ? 1 : -1;
}

/* The display transform's settings for display d in this session, with
 * `scale` the linear exposure. */
static void session_display_params(const struct session *se, enum rd_display d, double scale,
				   struct rd_display_params *p)
{
	rd_display_params_default(d, p);
	p->exposure = scale;
	p->blue_fix = se->blue_fix;
	if (se->y_min > 0)
		p->y_min = se->y_min;
	if (se->y_max > 0)
		p->y_max = se->y_max;
	p->remap = se->remap;
	p->remap_to = se->remap_to;
}

/* The ST 2086 metadata sent with display d's frames and PNGs: the
 * display's defaults (its primaries, D65, Y_MAX, Y_MIN) where the session
 * overrides nothing. */
static void session_mastering(const struct session *se, enum rd_display d, struct rd_hdrmeta *m)
{
	struct rd_display_params p;
	session_display_params(se, d, 1.0, &p);
	if (rd_hdrmeta_default(d == RD_DISPLAY_P3D65_PQ_1000 ? RD_SPACE_P3D65 : RD_SPACE_REC2020,
			       p.y_max, p.y_min, m, NULL) != RD_OK)
		memset(m, 0, sizeof(*m));
	if (se->mdcv_prim_set)
		m->mastering = se->mdcv_prim;
	if (se->mdcv_max > 0)
		m->max_lum = se->mdcv_max;
	if (se->mdcv_min >= 0)
		m->min_lum = se->mdcv_min;
}

/* The luminance of a light in its own unit: cd (point, spot), nits
 * (area, sphere and mesh lights, the environment's scale) or lux (the sun,
 * facing it); *unit names it. */
static double light_intensity(enum rd_color_space space, const struct rd_light *l,
			      const char **unit)
{
	double y = rd_color_luminance(space, l->radiance);
	switch (l->kind) {
	case RD_LIGHT_POINT:
	case RD_LIGHT_SPOT:
		*unit = "cd";
		return y;
	case RD_LIGHT_SUN:
		/* E = L pi sin^2(a), sin^2 = omc (2 - omc): scene_json.c's rule */
		*unit = "lux";
		return y * 3.14159265358979 * (double)l->sun_omc * (2 - (double)l->sun_omc);
	default:
		*unit = "nits";
		return y;
	}
}

/* Applies one edit; 0 or -1 with se->error set. Resets the accumulation
 * only where the image changes (camera, render settings); display edits
 * keep every sample. */
/* Whether v is an integer number in lo..hi. */
static int int_in(const cJSON *v, double lo, double hi)
{
	return cJSON_IsNumber(v) && v->valuedouble >= lo && v->valuedouble <= hi &&
	       v->valuedouble == floor(v->valuedouble);
}

/* The render settings of a render edit or, with seeds, of a create
 * request: max_bounces (-1..1024) and bounces_per_tick (1..64) integers,
 * regen "sync" or "continuous", seed (create: an integer 0..2^32-1). The
 * fields given replace set's; 0, or -1 with why filled and set untouched. */
static int parse_render_settings(const cJSON *j, int seeds, struct rd_render_settings *set,
				 char *why, size_t cap)
{
	const cJSON *mb = cJSON_GetObjectItemCaseSensitive(j, "max_bounces");
	const cJSON *bpt = cJSON_GetObjectItemCaseSensitive(j, "bounces_per_tick");
	const cJSON *rg = cJSON_GetObjectItemCaseSensitive(j, "regen");
	const cJSON *sd = seeds ? cJSON_GetObjectItemCaseSensitive(j, "seed") : NULL;
	if ((mb && !int_in(mb, -1, 1024)) || (bpt && !int_in(bpt, 1, 64)) ||
	    (rg && (!cJSON_IsString(rg) || (strcmp(rg->valuestring, "sync") != 0 &&
					     strcmp(rg->valuestring, "continuous") != 0))) ||
	    (sd && !int_in(sd, 0, 4294967295.0))) {
		snprintf(why, cap, "max_bounces an integer -1..1024, bounces_per_tick 1..64, regen "
			 "sync or continuous%s", seeds ? ", seed an integer 0..4294967295" : "");
		return -1;
	}
	if (mb)
		set->max_bounces = mb->valueint;
	if (bpt)
		set->bounces_per_tick = bpt->valueint;
	if (rg)
		set->regen = rg->valuestring[0] == 's' ? RD_REGEN_SYNC : RD_REGEN_CONTINUOUS;
	if (sd)
		set->seed = (uint32_t)sd->valuedouble; /* valueint saturates at INT_MAX */
	return 0;
}

static int apply_edit(struct rd_service *s, struct session *se, const char *text, int dry)
{
	cJSON *j = cJSON_Parse(text);
	const cJSON *type = j ? cJSON_GetObjectItemCaseSensitive(j, "type") : NULL;
	int rc = -1, reset = 0;
	(void)s;
	se->error[0] = '\0';
	if (!cJSON_IsString(type)) {
		snprintf(se->error, sizeof(se->error), "bad_edit: an object with a type");
		goto out;
	}
	if (dry && type->valuestring[0] == '_') { /* internal edits: never from a client */
		snprintf(se->error, sizeof(se->error), "bad_edit: unknown edit type '%.60s'",
			 type->valuestring);
		goto out;
	}
	if (strcmp(type->valuestring, "camera") == 0) {
		struct rd_camera c = dry ? se->cam_snap : se->scene->camera;
		const cJSON *fov = cJSON_GetObjectItemCaseSensitive(j, "vfov_deg");
		const double *off = (dry ? se->scene_ro : se->scene)->world_offset;
		if (get_point(j, "origin", off, &c.origin) < 0 || get_point(j, "target", off, &c.target) < 0 ||
		    get_vec3(j, "up", &c.up) < 0) {
			snprintf(se->error, sizeof(se->error), "bad_edit: camera vectors are 3 finite numbers");
			goto out;
		}
		if (fov && (!cJSON_IsNumber(fov) || !(fov->valuedouble > 0 && fov->valuedouble < 179))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: vfov_deg in (0, 179)");
			goto out;
		}
		if (fov)
			c.vfov_deg = (float)fov->valuedouble;
		const cJSON *nc = cJSON_GetObjectItemCaseSensitive(j, "near_clip");
		if (nc && (!cJSON_IsNumber(nc) || !(nc->valuedouble >= 0 && nc->valuedouble < 1e30))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: near_clip in [0, 1e30) m");
			goto out;
		}
		if (nc)
			c.near_clip = (float)nc->valuedouble;
		rd_vec3 f = rd_v3_sub(c.target, c.origin);
		if (!(rd_v3_len(f) > 0) || !(rd_v3_len(rd_v3_cross(f, c.up)) > 0)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: target equals origin or up is "
				 "along the view");
			goto out;
		}
		if (dry)
			goto ok;
		se->scene->camera = c;
		reset = 1;
	} else if (strcmp(type->valuestring, "exposure") == 0) {
		const cJSON *st = cJSON_GetObjectItemCaseSensitive(j, "stops");
		if (!cJSON_IsNumber(st) || !(fabs(st->valuedouble) <= 64)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: stops in -64..64");
			goto out;
		}
		if (dry)
			goto ok;
		se->exposure_stops = st->valuedouble;
	} else if (strcmp(type->valuestring, "display") == 0) {
		/* {"display", "y_min", "y_max", "blue_fix", "remap"}, each
		 * optional: the colour pipeline re-runs on the same samples */
		const cJSON *d = cJSON_GetObjectItemCaseSensitive(j, "display");
		const cJSON *ymn = cJSON_GetObjectItemCaseSensitive(j, "y_min");
		const cJSON *ymx = cJSON_GetObjectItemCaseSensitive(j, "y_max");
		const cJSON *bf = cJSON_GetObjectItemCaseSensitive(j, "blue_fix");
		const cJSON *rm = cJSON_GetObjectItemCaseSensitive(j, "remap");
		enum rd_display dsp = se->display;
		struct rd_primaries rp;
		struct rd_aces_spline ts;
		if (d && (!cJSON_IsString(d) || rd_display_parse(d->valuestring, &dsp) != 0)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: unknown display");
			goto out;
		}
		if ((ymn && !cJSON_IsNumber(ymn)) || (ymx && !cJSON_IsNumber(ymx)) ||
		    (bf && (!cJSON_IsNumber(bf) || !(bf->valuedouble >= 0 && bf->valuedouble <= 1)))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: y_min and y_max are numbers "
				 "(cd/m^2), blue_fix 0..1");
			goto out;
		}
		/* the tone scale's rule, with the session's values for the
		 * one not given (at a check: the defaults) */
		double y0 = ymn ? ymn->valuedouble : se->y_min > 0 ? se->y_min : 0.0001;
		double y1 = ymx ? ymx->valuedouble : se->y_max > 0 ? se->y_max : 1000;
		if ((ymn || ymx) && (!(y0 > 0 && y0 <= 0.02 && y1 >= 48 && y1 <= 10000) ||
				     rd_aces_spline_ssts(y0, 15, y1, &ts) != 0)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: y_min in (0, 0.02], y_max in "
				 "[48, 10000] cd/m^2");
			goto out;
		}
		if (rm && !cJSON_IsNull(rm) && (!cJSON_IsObject(rm) || get_primaries(rm, &rp) != 1)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: remap: null, or "
				 "{\"primaries\":[[x,y],[x,y],[x,y]],\"white\":[x,y]} that are not degenerate");
			goto out;
		}
		if (dry)
			goto ok;
		se->display = dsp;
		if (ymn)
			se->y_min = y0;
		if (ymx)
			se->y_max = y1;
		if (bf)
			se->blue_fix = bf->valuedouble;
		if (rm) {
			se->remap = !cJSON_IsNull(rm);
			if (se->remap)
				se->remap_to = rp;
		}
		if (ymn || ymx || bf || rm)
			se->disp_gen++;
	} else if (strcmp(type->valuestring, "hdr10") == 0) {
		/* ST 2086 overrides: {"max_nits", "min_nits", "primaries",
		 * "white"} or {"reset": true} */
		const cJSON *rs = cJSON_GetObjectItemCaseSensitive(j, "reset");
		const cJSON *mx = cJSON_GetObjectItemCaseSensitive(j, "max_nits");
		const cJSON *mn = cJSON_GetObjectItemCaseSensitive(j, "min_nits");
		int hp = cJSON_GetObjectItemCaseSensitive(j, "primaries") ||
			 cJSON_GetObjectItemCaseSensitive(j, "white");
		struct rd_primaries mp;
		if ((rs && !cJSON_IsBool(rs)) ||
		    (mx && (!cJSON_IsNumber(mx) || !(mx->valuedouble >= 1 && mx->valuedouble <= 10000))) ||
		    (mn && (!cJSON_IsNumber(mn) || !(mn->valuedouble >= 0 && mn->valuedouble <= 100))) ||
		    (mx && mn && !(mn->valuedouble < mx->valuedouble)) || (hp && get_primaries(j, &mp) != 1)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: max_nits 1..10000, min_nits "
				 "0..100 and below max_nits, primaries [[x,y] x3] with white [x,y], or "
				 "reset: true");
			goto out;
		}
		if (dry)
			goto ok;
		if (cJSON_IsTrue(rs)) {
			se->mdcv_prim_set = 0;
			se->mdcv_max = 0;
			se->mdcv_min = -1;
		}
		if (mx)
			se->mdcv_max = mx->valuedouble;
		if (mn)
			se->mdcv_min = mn->valuedouble;
		if (hp) {
			se->mdcv_prim = mp;
			se->mdcv_prim_set = 1;
		}
	} else if (strcmp(type->valuestring, "resolution_scale") == 0) {
		const cJSON *sc = cJSON_GetObjectItemCaseSensitive(j, "scale");
		if (!cJSON_IsNumber(sc) || !(sc->valuedouble >= 0.1 && sc->valuedouble <= 1)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: scale 0.1..1");
			goto out;
		}
		if (dry)
			goto ok;
		struct rd_error err;
		if (remake_renderers(se, &se->set, sc->valuedouble, &err)) {
			snprintf(se->error, sizeof(se->error), "internal: %.200s", err.msg);
			goto out;
		}
		reset = 1;
	} else if (strcmp(type->valuestring, "overlay") == 0) {
		const cJSON *nt = cJSON_GetObjectItemCaseSensitive(j, "nits");
		if (!cJSON_IsNumber(nt) || !(nt->valuedouble >= 80 && nt->valuedouble <= 300)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: nits 80..300 (the overlay's "
				 "white; the image itself is PUT .../overlay)");
			goto out;
		}
		if (dry)
			goto ok;
		se->overlay_nits = nt->valuedouble;
	} else if (strcmp(type->valuestring, "_overlay") == 0) {
		pthread_mutex_lock(&se->emu);
		struct overlay_up *u = se->ov_ready;
		se->ov_ready = NULL;
		pthread_mutex_unlock(&se->emu);
		if (u && (!u->rgba || (u->w == se->set.width && u->h == se->set.height))) {
			rd_free(se->overlay);
			se->overlay = u->rgba;
			u->rgba = NULL;
		} else if (u) {
			snprintf(se->error, sizeof(se->error), "bad_overlay: %dx%d, the session is %dx%d",
				 u->w, u->h, se->set.width, se->set.height);
		}
		if (u)
			rd_free(u->rgba);
		rd_free(u);
	} else if (strcmp(type->valuestring, "light") == 0 || strcmp(type->valuestring, "material") == 0) {
		/* light: {"index", "scale", "intensity", "color", "position",
		 * "direction", "kind", "cone_angle_deg", "blend", "radius",
		 * "angular_diameter_deg"}; material:
		 * {"name", "albedo" (rendering space, 0..1), "roughness",
		 * "emission_scale"}. They change the image: accumulation reset,
		 * BVH kept (a light that is geometry is moved as a geometry edit,
		 * which needs the BVH rebuild of a later version: refused) */
		int is_light = type->valuestring[0] == 'l';
		const cJSON *sc = cJSON_GetObjectItemCaseSensitive(j, is_light ? "scale" : "emission_scale");
		if (sc && (!cJSON_IsNumber(sc) || !(sc->valuedouble > 0 && sc->valuedouble < 1e6))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: scale in (0, 1e6)");
			goto out;
		}
		const struct rd_scene *scn = dry ? se->scene_ro : se->scene;
		if (is_light) {
			const cJSON *ix = cJSON_GetObjectItemCaseSensitive(j, "index");
			rd_vec3 pos, dir;
			int hp = get_point(j, "position", scn->world_offset, &pos),
			    hd = get_vec3(j, "direction", &dir);
			if (!cJSON_IsNumber(ix) || ix->valuedouble < 0 || ix->valuedouble >= (double)scn->nlights ||
			    ix->valuedouble != floor(ix->valuedouble)) {
				snprintf(se->error, sizeof(se->error), "bad_edit: index: a light of the scene "
					 "(0..%zu)", scn->nlights ? scn->nlights - 1 : 0);
				goto out;
			}
			const struct rd_light *l = &scn->lights[ix->valueint];
			int analytic = l->kind == RD_LIGHT_POINT || l->kind == RD_LIGHT_SPOT ||
				       l->kind == RD_LIGHT_SPHERE || l->kind == RD_LIGHT_SUN;
			if (hp < 0 || hd < 0 || ((hp || hd) && !analytic) ||
			    (hd && !(rd_v3_len(dir) > 0))) {
				snprintf(se->error, sizeof(se->error), "bad_edit: position/direction are 3 finite "
					 "numbers, for point, spot, sphere and sun lights only");
				goto out;
			}
			/* intensity in the light's own unit (cd, nits or lux) and a
			 * colour in a picker space, kept at the light's luminance */
			const cJSON *in = cJSON_GetObjectItemCaseSensitive(j, "intensity");
			const cJSON *cs = cJSON_GetObjectItemCaseSensitive(j, "color_space");
			rd_vec3 col;
			int hc = get_vec3(j, "color", &col);
			enum rd_color_space pick = scn->space;
			if ((in && (!cJSON_IsNumber(in) || !(in->valuedouble > 0 && in->valuedouble < 1e12))) ||
			    hc < 0 || (cs && (!cJSON_IsString(cs) || rd_color_space_parse(cs->valuestring, &pick) != 0))) {
				snprintf(se->error, sizeof(se->error), "bad_edit: intensity > 0 (cd, nits or lux, "
					 "as the scene listing says), color 3 numbers >= 0, color_space rec709, "
					 "acescg, ap0, rec2020 or p3d65");
				goto out;
			}
			float pm[3][3];
			rd_color_matrix_space(pick, scn->space, pm);
			if (hc)
				col = rd_color_apply(pm, col);
			int geometry = l->kind == RD_LIGHT_RECT || l->kind == RD_LIGHT_TRIANGLE;
			if ((in || hc) && (l->kind == RD_LIGHT_ENV ||
					   (geometry && l->textured))) {
				snprintf(se->error, sizeof(se->error), "bad_edit: intensity and color are for "
					 "lights without a texture (the environment takes scale)");
				goto out;
			}
			if (hc && (col.x < 0 || col.y < 0 || col.z < 0 ||
				   !(rd_color_luminance(scn->space, col) > 0))) {
				snprintf(se->error, sizeof(se->error), "bad_edit: color: >= 0 in the rendering "
					 "space, with luminance");
				goto out;
			}
			/* the light's shape, its amount in its unit kept: point <->
			 * spot (kind), a spot's cone and blend, a sphere's radius, a
			 * sun's angular diameter */
			const cJSON *kd = cJSON_GetObjectItemCaseSensitive(j, "kind");
			const cJSON *ca = cJSON_GetObjectItemCaseSensitive(j, "cone_angle_deg");
			const cJSON *bl = cJSON_GetObjectItemCaseSensitive(j, "blend");
			const cJSON *ra = cJSON_GetObjectItemCaseSensitive(j, "radius");
			const cJSON *ad = cJSON_GetObjectItemCaseSensitive(j, "angular_diameter_deg");
			int pointlike = l->kind == RD_LIGHT_POINT || l->kind == RD_LIGHT_SPOT;
			enum rd_light_kind to = l->kind;
			if (kd && pointlike && cJSON_IsString(kd))
				to = !strcmp(kd->valuestring, "point") ? RD_LIGHT_POINT
				   : !strcmp(kd->valuestring, "spot")  ? RD_LIGHT_SPOT
								       : RD_LIGHT_ENV;
			if (kd && (!pointlike || to == RD_LIGHT_ENV)) {
				snprintf(se->error, sizeof(se->error), "bad_edit: kind: point or spot, for "
					 "point and spot lights");
				goto out;
			}
			if ((ca && (to != RD_LIGHT_SPOT || !cJSON_IsNumber(ca) ||
				    !(ca->valuedouble > 0 && ca->valuedouble <= 180))) ||
			    (bl && (to != RD_LIGHT_SPOT || !cJSON_IsNumber(bl) ||
				    !(bl->valuedouble >= 0 && bl->valuedouble <= 1))) ||
			    (ra && (l->kind != RD_LIGHT_SPHERE || !cJSON_IsNumber(ra) ||
				    !(ra->valuedouble > 0 && ra->valuedouble < 1e6))) ||
			    (ad && (l->kind != RD_LIGHT_SUN || !cJSON_IsNumber(ad) ||
				    !(ad->valuedouble > 0 && ad->valuedouble < 180)))) {
				snprintf(se->error, sizeof(se->error), "bad_edit: cone_angle_deg in (0, 180] "
					 "and blend 0..1 for spot lights, radius in (0, 1e6) m for sphere "
					 "lights, angular_diameter_deg in (0, 180) for suns");
				goto out;
			}
			if (to == RD_LIGHT_SPOT && l->kind == RD_LIGHT_POINT && !hd &&
			    !(rd_v3_len(l->n) > 0)) {
				snprintf(se->error, sizeof(se->error), "bad_edit: a point light made a spot "
					 "needs a direction");
				goto out;
			}
			if (dry)
				goto ok;
			struct rd_light *lw = &se->scene->lights[ix->valueint];
			if (hp && lw->kind != RD_LIGHT_SUN)
				lw->p = lw->c = pos;
			if (hd)
				lw->n = rd_v3_norm(dir);
			if (to != lw->kind || ca || bl) {
				/* a point made a spot starts from the scene format's
				 * cone (45 degrees, blend 0.15) */
				double outer = 45, blend = 0.15;
				if (lw->kind == RD_LIGHT_SPOT)
					rd_light_cone(lw, &outer, &blend);
				lw->kind = to;
				if (to == RD_LIGHT_SPOT)
					rd_light_set_cone(lw, (float)(ca ? ca->valuedouble : outer),
							  (float)(bl ? bl->valuedouble : blend));
			}
			if (ra)
				lw->radius = (float)ra->valuedouble; /* its nits kept */
			if (ad) { /* its lux kept: L sin^2 of the radius stays */
				double was = (double)lw->sun_omc * (2 - (double)lw->sun_omc);
				double now = rd_light_set_sun_size(lw, (float)ad->valuedouble);
				lw->radiance = rd_v3_scale(lw->radiance, (float)(was / now));
			}
			if (kd || ca || bl || ra || ad)
				rd_scene_light_refresh_power(se->scene, (size_t)ix->valueint);
			if (sc)
				rd_scene_light_scale(se->scene, (size_t)ix->valueint, (float)sc->valuedouble);
			if (in || hc) {
				const char *unit;
				double cur = light_intensity(se->scene->space, lw, &unit);
				double yl = rd_color_luminance(se->scene->space, lw->radiance);
				float k = in && cur > 0 ? (float)(in->valuedouble / cur) : 1.0f;
				rd_vec3 c = hc ? rd_v3_scale(col, (float)(yl / rd_color_luminance(se->scene->space, col)))
					       : lw->radiance;
				if (geometry) { /* the emitting material: all its triangles */
					size_t mi = se->scene->tri_material[lw->tri];
					struct rd_material *m = &se->scene->materials[mi];
					rd_vec3 was = m->radiance;
					for (size_t q = 0; hc && q < se->scene->nlights; q++) {
						struct rd_light *o = &se->scene->lights[q];
						if ((o->kind == RD_LIGHT_RECT || o->kind == RD_LIGHT_TRIANGLE) &&
						    se->scene->tri_material[o->tri] == mi)
							o->radiance = c;
					}
					if (hc)
						m->radiance = rd_v3_scale(c, rd_color_luminance(se->scene->space, was) /
									     (float)yl);
					if (k != 1.0f)
						rd_scene_material_emission_scale(se->scene, mi, k);
				} else {
					lw->radiance = c;
					if (k != 1.0f)
						rd_scene_light_scale(se->scene, (size_t)ix->valueint, k);
				}
			}
		} else {
			const cJSON *nm = cJSON_GetObjectItemCaseSensitive(j, "name");
			const cJSON *ro = cJSON_GetObjectItemCaseSensitive(j, "roughness");
			rd_vec3 alb;
			int ha = get_vec3(j, "albedo", &alb);
			long mi = -1;
			for (size_t k = 0; cJSON_IsString(nm) && k < scn->nmaterials; k++)
				if (!strcmp(scn->materials[k].name, nm->valuestring))
					mi = (long)k;
			if (mi < 0 || ha < 0 || (ha && (alb.x < 0 || alb.y < 0 || alb.z < 0 || alb.x > 1 ||
							alb.y > 1 || alb.z > 1)) ||
			    (ro && (!cJSON_IsNumber(ro) || ro->valuedouble < 0 || ro->valuedouble > 1 ||
				    scn->materials[mi].type == RD_MAT_LAMBERT ||
				    scn->materials[mi].type == RD_MAT_EMITTER)) ||
			    (sc && !(rd_v3_maxc(scn->materials[mi].radiance) > 0))) {
				/* (roughness on a material without a microfacet lobe
				 * would be accepted and change nothing: the scene
				 * format refuses it too) */
				snprintf(se->error, sizeof(se->error), "bad_edit: name of a material, albedo "
					 "in [0, 1], roughness 0..1 for conductor, dielectric, plastic and pbr "
					 "materials, emission_scale for emitters");
				goto out;
			}
			if (dry)
				goto ok;
			struct rd_material *m = &se->scene->materials[mi];
			if (ha)
				m->albedo = alb;
			if (ro)
				m->roughness = (float)ro->valuedouble;
			if (sc)
				rd_scene_material_emission_scale(se->scene, (size_t)mi, (float)sc->valuedouble);
		}
		/* remade renderers: the light tree holds the powers */
		struct rd_error err;
		remake_renderers(se, &se->set, se->res_scale, &err);
		reset = 1;
	} else if (strcmp(type->valuestring, "object") == 0) {
		/* checked here, built by geometry_edit, swapped in as "_swap" */
		const cJSON *id = cJSON_GetObjectItemCaseSensitive(j, "id");
		const struct rd_scene *scn = dry ? se->scene_ro : se->scene;
		struct rd_xform x;
		long oi = -1;
		for (size_t k = 0; cJSON_IsString(id) && k < scn->nobjects; k++)
			if (!strcmp(scn->objects[k].name, id->valuestring))
				oi = (long)k;
		if (oi < 0 || object_xform(j, scn->world_offset, rd_v3(0, 0, 0), &x) != 0) {
			snprintf(se->error, sizeof(se->error), "bad_edit: id: an object of the scene "
				 "listing; translate: 3 numbers, rotate: {axis: 3 numbers, degrees}, "
				 "scale: a number in (1e-6, 1e6), pivot: 3 numbers; at least one of "
				 "translate, rotate, scale");
			goto out;
		}
		if (dry)
			goto ok;
		snprintf(se->error, sizeof(se->error), "bad_edit: object edits go through POST /edits");
		goto out;
	} else if (strcmp(type->valuestring, "_swap") == 0) {
		pthread_mutex_lock(&se->emu);
		struct geo_swap *g = se->ready;
		se->ready = NULL;
		pthread_mutex_unlock(&se->emu);
		if (!g)
			goto ok;
		/* the swap: new positions and BVH, the moved lights, new renderers
		 * holding the new BVH; the old BVH goes when its last holder lets
		 * go (Embree must not re-commit a scene others trace) */
		rd_free(se->scene->positions);
		se->scene->positions = g->positions;
		for (int k = 0; k < g->nmoves; k++)
			rd_scene_object_transformed(se->scene, g->object[k], &g->x[k]);
		rd_accel_release(se->accel);
		se->accel = g->accel;
		struct rd_error err;
		remake_renderers(se, &se->set, se->res_scale, &err);
		rd_free(g);
		reset = 1;
	} else if (strcmp(type->valuestring, "weight") == 0) {
		const cJSON *wt = cJSON_GetObjectItemCaseSensitive(j, "weight");
		if (!cJSON_IsNumber(wt) || wt->valuedouble < 1 || wt->valuedouble > 16 ||
		    wt->valuedouble != floor(wt->valuedouble)) {
			snprintf(se->error, sizeof(se->error), "bad_edit: weight: an integer 1..16");
			goto out;
		}
		if (dry)
			goto ok;
		__atomic_store_n(&se->weight, wt->valueint, __ATOMIC_RELAXED);
	} else if (strcmp(type->valuestring, "target") == 0) {
		const cJSON *sp = cJSON_GetObjectItemCaseSensitive(j, "spp");
		const cJSON *er = cJSON_GetObjectItemCaseSensitive(j, "error");
		const cJSON *se_ = cJSON_GetObjectItemCaseSensitive(j, "seconds");
		const cJSON *ad = cJSON_GetObjectItemCaseSensitive(j, "adaptive");
		if ((ad && !cJSON_IsBool(ad)) ||
		    (sp && (!cJSON_IsNumber(sp) || sp->valuedouble < 0 || sp->valuedouble > 1e7)) ||
		    (er && (!cJSON_IsNumber(er) || !(er->valuedouble >= 0 && er->valuedouble < 1e6))) ||
		    (se_ && (!cJSON_IsNumber(se_) || !(se_->valuedouble >= 0 && se_->valuedouble < 1e7)))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: spp 0..1e7, error >= 0, seconds "
				 ">= 0 (0: no target), adaptive true or false");
			goto out;
		}
		if (dry)
			goto ok;
		if (sp)
			se->target_spp = sp->valueint;
		if (er)
			se->target_error = er->valuedouble;
		if (se_)
			se->target_seconds = se_->valuedouble;
		if (ad)
			se->adaptive = cJSON_IsTrue(ad);
		/* adaptive sampling: tiles below their share of the error target
		 * take no new paths (the renderer's setting, kept by remade
		 * renderers) */
		double te = se->adaptive ? se->target_error : 0;
		if (te != se->set.target_error) {
			se->set.target_error = te;
			rd_renderer_set_target_error(se->r, te);
		}
	} else if (strcmp(type->valuestring, "resize") == 0) {
		const cJSON *wv = cJSON_GetObjectItemCaseSensitive(j, "width");
		const cJSON *hv = cJSON_GetObjectItemCaseSensitive(j, "height");
		if (!cJSON_IsNumber(wv) || !cJSON_IsNumber(hv) || wv->valuedouble < 1 ||
		    hv->valuedouble < 1 || wv->valuedouble > 16384 || hv->valuedouble > 16384 ||
		    wv->valuedouble * hv->valuedouble > 3840.0 * 2160) {
			snprintf(se->error, sizeof(se->error), "bad_edit: width and height 1..16384, at "
				 "most 3840x2160 pixels");
			goto out;
		}
		if (dry)
			goto ok;
		if (resize(se, wv->valueint, hv->valueint) != 0) {
			snprintf(se->error, sizeof(se->error), "internal: out of memory resizing");
			goto out;
		}
	} else if (strcmp(type->valuestring, "bloom") == 0) {
		const cJSON *in = cJSON_GetObjectItemCaseSensitive(j, "intensity");
		const cJSON *ra = cJSON_GetObjectItemCaseSensitive(j, "radius");
		if (!cJSON_IsNumber(in) || !(in->valuedouble >= 0 && in->valuedouble <= 1000) ||
		    (ra && (!cJSON_IsNumber(ra) || !(ra->valuedouble > 0 && ra->valuedouble <= 1)))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: intensity 0..1000 (0: off), "
				 "radius in (0, 1]");
			goto out;
		}
		if (dry)
			goto ok;
		se->bloom = (float)in->valuedouble;
		if (ra)
			se->bloom_radius = (float)ra->valuedouble;
	} else if (strcmp(type->valuestring, "debug_view") == 0) {
		const cJSON *v = cJSON_GetObjectItemCaseSensitive(j, "view");
		int view = cJSON_IsString(v) && !strcmp(v->valuestring, "none") ? 0
			   : cJSON_IsString(v) ? rd_session_debug_view_parse(v->valuestring) : -1;
		if (view < 0) {
			snprintf(se->error, sizeof(se->error), "bad_edit: view none, luminance, "
				 "luminance-display, gamut or split");
			goto out;
		}
		if (dry)
			goto ok;
		se->debug_view = view;
	} else if (strcmp(type->valuestring, "render") == 0) {
		struct rd_render_settings set = se->set;
		char why[160];
		if (parse_render_settings(j, 0, &set, why, sizeof(why))) {
			snprintf(se->error, sizeof(se->error), "bad_edit: %s", why);
			goto out;
		}
		if (dry)
			goto ok;
		struct rd_error err;
		if (remake_renderers(se, &set, se->res_scale, &err)) {
			snprintf(se->error, sizeof(se->error), "internal: %.200s", err.msg);
			goto out;
		}
		se->resets++;
	} else if (strcmp(type->valuestring, "pause") == 0 || strcmp(type->valuestring, "resume") == 0) {
		if (dry)
			goto ok;
		se->paused = type->valuestring[0] == 'p';
	} else {
		snprintf(se->error, sizeof(se->error), "bad_edit: unknown edit type '%.60s'",
			 type->valuestring);
		goto out;
	}
	if (dry)
		goto ok;
	if (reset) {
		se->nhist = 0;
		se->last_error = 0;
		se->render_s = 0;
		se->next_hist = 0;
		rd_renderer_reset(se->r);
		if (se->preview) {
			rd_renderer_reset(se->preview);
			se->interact_until = rd_time_now() + INTERACT_S;
		}
		se->resets++;
	}
ok:
	rc = 0;
out:
	cJSON_Delete(j);
	return rc;
}

/* Checks an edit without applying it (under se->mu, as apply_edit reads
 * the scene); 0, or -1 with the reason in why. */
static int check_edit(struct rd_service *s, struct session *se, const char *text, char *why,
		      size_t cap)
{
	/* a scratch session holding only what a check reads: the camera
	 * snapshot (emu, never held while rendering) */
	struct session *tmp = rd_calloc(1, sizeof(*tmp));
	int rc;
	if (!tmp) {
		snprintf(why, cap, "internal: out of memory");
		return -1;
	}
	pthread_mutex_lock(&se->emu);
	tmp->cam_snap = se->cam_snap;
	tmp->scene_ro = se->scene;
	pthread_mutex_unlock(&se->emu);
	rc = apply_edit(s, tmp, text, 1);
	snprintf(why, cap, "%s", tmp->error);
	rd_free(tmp);
	return rc;
}

/* Queues an edit (copied); its sequence number, or 0 when the queue is
 * full. */
static uint64_t queue_edit(struct session *se, const char *text)
{
	uint64_t seq = 0;
	pthread_mutex_lock(&se->emu);
	if (se->nedits < MAX_EDITS) {
		char *c = rd_malloc(strlen(text) + 1);
		if (c) {
			strcpy(c, text);
			se->edits[se->nedits++] = c;
			seq = se->edit_seq_queued + (uint64_t)se->nedits;
		}
	}
	pthread_mutex_unlock(&se->emu);
	return seq;
}

/* --- frames --- */

struct upscale_job {
	struct rd_image_view in, out;
	int tasks;
};

static void upscale_task(void *ctx, int task, int worker)
{
	struct upscale_job *j = ctx;
	(void)worker;
	rd_upscale_rows(&j->in, &j->out, j->out.height * task / j->tasks,
			j->out.height * (task + 1) / j->tasks, NULL);
}

/* se->mean at the session's size (se->mu): the main renderer's mean, or
 * the interaction renderer's, upscaled on the pool where it renders
 * smaller. */
static void session_mean(struct rd_service *s, struct session *se, int preview)
{
	const struct rd_accum *a = rd_renderer_accum(preview ? se->preview : se->r);
	int w = se->set.width, h = se->set.height;
	if (a->width == w && a->height == h) {
		rd_accum_mean(a, se->mean);
		return;
	}
	float *small = preview ? se->pmean : se->smean;
	rd_accum_mean(a, small);
	struct upscale_job j = {
		{a->width, a->height, 3 * sizeof(float) * (size_t)a->width, RD_PIXEL_RGB32F, small},
		{w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, se->mean},
		ENCODE_TASKS};
	rd_pool_run(s->pool, ENCODE_TASKS, upscale_task, &j);
}

static const struct rd_lut3d *lut_for(struct session *se, enum rd_display d)
{
	for (int i = 0; i < LUT_SLOTS; i++)
		if (se->luts[i].valid && se->luts[i].display == d && se->luts[i].gen == se->disp_gen)
			return &se->luts[i].lut;
	/* a free slot, else one of older settings, else the first */
	int k = -1;
	for (int i = 0; i < LUT_SLOTS && k < 0; i++)
		if (!se->luts[i].valid)
			k = i;
	for (int i = 0; i < LUT_SLOTS && k < 0; i++)
		if (se->luts[i].gen != se->disp_gen)
			k = i;
	if (k < 0)
		k = 0;
	if (se->luts[k].valid)
		rd_lut3d_release(&se->luts[k].lut);
	se->luts[k].valid = 0;
	struct rd_display_params p;
	struct rd_aces a;
	session_display_params(se, d, 1.0, &p);
	if (rd_aces_init(&a, se->scene->space, &p, NULL) ||
	    rd_lut3d_build(&se->luts[k].lut, &a, RD_LUT3D_SIZE, NULL))
		return NULL;
	se->luts[k].valid = 1;
	se->luts[k].display = d;
	se->luts[k].gen = se->disp_gen;
	return &se->luts[k].lut;
}

struct encode_job {
	const struct rd_lut3d *lut;
	float scale;
	const float *img;
	int w, h;
	uint32_t seed;
	enum rd_frame_format fmt;
	void *out;
	size_t stride;
	struct rd_frame_levels lv[ENCODE_TASKS];
	int tasks;
};

static void encode_task(void *ctx, int task, int worker)
{
	struct encode_job *j = ctx;
	int y0 = j->h * task / j->tasks, y1 = j->h * (task + 1) / j->tasks;
	(void)worker;
	rd_frame_encode_rows(j->lut, j->scale, j->img, j->w, y0, y1, j->seed, j->fmt, j->out,
			     j->stride, &j->lv[task]);
}

/* The overlay composited into an encoded frame: its pixels with alpha > 0
 * go through the analytic transform with the UI blended in
 * (rd_aces_apply_overlay) and are quantised again, undithered. The cost
 * follows the overlay's coverage. */
static void composite_overlay(struct session *se, enum rd_display d, const float *img,
			      float scale, enum rd_frame_format fmt, unsigned char *pix)
{
	struct rd_display_params p;
	struct rd_aces a;
	struct rd_aces_overlay ov;
	size_t n = (size_t)se->set.width * (size_t)se->set.height;
	session_display_params(se, d, scale, &p);
	if (rd_aces_init(&a, se->scene->space, &p, NULL) ||
	    rd_aces_overlay_init(&ov, se->overlay_nits, 5.0, NULL))
		return;
	for (size_t i = 0; i < n; i++) {
		const unsigned char *u = se->overlay + 4 * i;
		if (!u[3])
			continue;
		double in[3] = {img[3 * i], img[3 * i + 1], img[3 * i + 2]}, ui[4], o[3];
		for (int c = 0; c < 3; c++)
			ui[c] = rd_color_srgb_decode(u[c] / 255.0f);
		ui[3] = u[3] / 255.0;
		rd_aces_apply_overlay(&a, in, ui, &ov, o);
		if (fmt == RD_FRAME_RGBA8) {
			for (int c = 0; c < 3; c++)
				pix[4 * i + (size_t)c] = (unsigned char)lrint(fmin(fmax(o[c], 0), 1) * 255);
			pix[4 * i + 3] = 255;
		} else if (fmt == RD_FRAME_RGB10A2) {
			uint32_t wd = 3u << 30;
			for (int c = 0; c < 3; c++)
				wd |= (uint32_t)lrint(fmin(fmax(o[c], 0), 1) * 1023) << (10 * c);
			for (int b = 0; b < 4; b++)
				pix[4 * i + (size_t)b] = (unsigned char)(wd >> (8 * b));
		} else {
			uint16_t hv[4] = {rd_frame_half((float)o[0]), rd_frame_half((float)o[1]),
					  rd_frame_half((float)o[2]), rd_frame_half(1.0f)};
			for (int c = 0; c < 4; c++) {
				pix[8 * i + 2 * (size_t)c] = (unsigned char)(hv[c] & 255);
				pix[8 * i + 2 * (size_t)c + 1] = (unsigned char)(hv[c] >> 8);
			}
		}
	}
}

static int session_target_reached(struct session *se);

static void send_frame(struct rd_service *s, struct session *se, struct sub *sb, double now,
		       int preview)
{
	int w = se->set.width, h = se->set.height;
	const struct rd_lut3d *lut = lut_for(se, sb->display);
	struct rd_error err;
	if (!lut)
		return;
	double t0 = rd_time_now();
	float scale = rd_camera_exposure_scale(&se->scene->camera) * (float)exp2(se->exposure_stops);
	struct rd_frame_levels lv = {0};
	enum rd_frame_format fmt = se->debug_view ? RD_FRAME_RGBA8 : sb->fmt;
	size_t bpp = rd_frame_format_bytes(fmt);
	const float *img = se->mean;
	if (se->bloom > 0 && !se->debug_view) {
		/* bloom on a copy: the accumulation keeps the radiance */
		size_t bytes = 3 * sizeof(float) * (size_t)w * (size_t)h;
		if (!se->fx)
			se->fx = rd_malloc(bytes);
		if (!se->have_bloom_sc && rd_bloom_scratch_init(&se->bloom_sc, w, h, NULL) == RD_OK)
			se->have_bloom_sc = 1;
		if (se->fx && se->have_bloom_sc) {
			memcpy(se->fx, se->mean, bytes);
			struct rd_bloom_params bp;
			rd_bloom_params_default(&bp);
			bp.ev100 = (float)log2(1.0 / (1.2 * (double)scale));
			bp.intensity = se->bloom;
			if (se->bloom_radius > 0)
				bp.radius = se->bloom_radius;
			struct rd_image_view v = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F, se->fx};
			if (bp.ev100 > -30 && bp.ev100 < 40 && rd_bloom_apply(&bp, &v, &se->bloom_sc, NULL) >= 0)
				img = se->fx;
		}
	}
	if (se->debug_view) {
		struct rd_image_view in = {w, h, 3 * sizeof(float) * (size_t)w, RD_PIXEL_RGB32F,
					   (void *)se->mean};
		struct rd_image_view out = {w, h, 4 * (size_t)w, RD_PIXEL_RGBA8, sb->pix};
		if (se->debug_view == RD_DEBUG_LUMINANCE) {
			struct rd_debugview_luminance_params p = {se->scene->space, 1.0f, 1};
			rd_debugview_luminance(&p, &in, &out, NULL);
		} else if (se->debug_view == RD_DEBUG_GAMUT) {
			struct rd_debugview_gamut_params p = {se->scene->space, scale, 0.0f};
			rd_debugview_gamut(&p, &in, &out, NULL);
		} else {
			/* after tone mapping (the subscriber's display) or the SDR /
			 * HDR split: the analytic transform, as rayd render does */
			rd_session_debug_rgba(se->mean, w, h, scale, se->scene->space, sb->display,
					      se->debug_view, sb->pix, NULL);
		}
	} else {
		/* rows split over the pool (the scheduler would wait anyway) */
		struct encode_job ej;
		memset(&ej, 0, sizeof(ej));
		ej.lut = lut;
		ej.scale = scale;
		ej.img = img;
		ej.w = w;
		ej.h = h;
		ej.seed = (uint32_t)sb->seq;
		ej.fmt = fmt;
		ej.out = sb->pix;
		ej.stride = (size_t)w * bpp;
		ej.tasks = ENCODE_TASKS;
		rd_pool_run(s->pool, ENCODE_TASKS, encode_task, &ej);
		for (int k = 0; k < ENCODE_TASKS; k++) {
			lv.max_cll = fmax(lv.max_cll, ej.lv[k].max_cll);
			lv.fall_sum += ej.lv[k].fall_sum;
			lv.pixels += ej.lv[k].pixels;
		}
	}
	if (se->overlay && !se->debug_view)
		composite_overlay(se, sb->display, img, scale, fmt, sb->pix);
	double enc0 = rd_time_now();

	struct rd_frame_header hd;
	memset(&hd, 0, sizeof(hd));
	snprintf(hd.session, sizeof(hd.session), "%s", se->id);
	hd.sequence = ++sb->seq;
	hd.edit_seq = se->edit_seq;
	hd.width = (uint32_t)w;
	hd.height = (uint32_t)h;
	hd.format = (enum rd_framepack_format)fmt;
	int hdr = !se->debug_view && rd_display_is_ssts(sb->display);
	hd.transfer = se->debug_view ? RD_FRAMEPACK_TRANSFER_SRGB
		      : sb->display == RD_DISPLAY_SCRGB ? RD_FRAMEPACK_TRANSFER_LINEAR
		      : hdr ? RD_FRAMEPACK_TRANSFER_PQ
		      : sb->display == RD_DISPLAY_SDR_SRGB ? RD_FRAMEPACK_TRANSFER_SRGB
							   : RD_FRAMEPACK_TRANSFER_BT1886;
	hd.primaries = se->debug_view ? RD_FRAMEPACK_PRIMARIES_BT709
		       : sb->display == RD_DISPLAY_P3D65_PQ_1000 ? RD_FRAMEPACK_PRIMARIES_P3D65
		       : (hdr && sb->display != RD_DISPLAY_SCRGB) ? RD_FRAMEPACK_PRIMARIES_BT2020
								   : RD_FRAMEPACK_PRIMARIES_BT709;
	uint32_t spp_min;
	double spp_mean;
	const struct rd_accum *acc = rd_renderer_accum(preview ? se->preview : se->r);
	rd_accum_spp(acc, &spp_min, &spp_mean);
	hd.spp_min = spp_min;
	hd.spp_mean = (float)spp_mean;
	hd.error = (float)rd_accum_relmse_estimate(acc);
	if (preview)
		hd.flags |= RD_FRAME_FLAG_PREVIEW;
	else if (session_target_reached(se))
		hd.flags |= RD_FRAME_FLAG_FINAL; /* the last frame's samples: no more come */
	hd.render_ms = (float)((enc0 - t0) * 1e3);
	if (hdr && lv.pixels) {
		struct rd_hdrmeta m;
		struct rd_hdrmeta_png u;
		session_mastering(se, sb->display, &m);
		se->last_cll = lv.max_cll;
		se->last_fall = lv.fall_sum / (double)lv.pixels;
		m.max_cll = se->last_cll;
		m.max_fall = se->last_fall;
		rd_hdrmeta_to_png(&m, &u);
		/* both groups are filled below: frame.md's readers take the
		 * ST 2086 fields only with bit 0 set */
		hd.flags |= RD_FRAME_FLAG_MDCV | RD_FRAME_FLAG_CLL;
		hd.max_cll = (uint16_t)fmin(65535, lrint(lv.max_cll));
		hd.max_fall = (uint16_t)fmin(65535, lrint(se->last_fall));
		memcpy(hd.mdcv_xy, u.xy, sizeof(hd.mdcv_xy));
		hd.mdcv_max_lum = u.max_lum;
		hd.mdcv_min_lum = u.min_lum;
	}
	size_t cap = rd_framepack_message_bound(hd.format, w, h, sb->fp.encoding);
	struct rd_ws_buf *b = cap ? rd_ws_buf_new(cap) : NULL;
	size_t len = 0;
	if (!b)
		return;
	if (rd_framepack_pack(sb->enc, &sb->fp, &hd, sb->pix, (size_t)w * bpp,
			      b->data + RD_WS_BUF_PAYLOAD, cap, &len, &err) == RD_OK) {
		rd_ws_buf_finish(b, len);
		if (rd_ws_conn_send_latest(sb->conn, b))
			s->drops_total++;
		s->frames_total++;
	}
	rd_ws_buf_release(b);
	sb->next_t = now + sb->interval;
}

/* --- the scheduler --- */

/* Whether the session has reached a stop target (se->mu): the status's
 * "done" and frame.md's final flag. A pause is not a target: a paused
 * session without one is not done (it said so once, when "done" was
 * "not ticking"). */
static int session_target_reached(struct session *se)
{
	uint32_t spp_min;
	double spp_mean;
	rd_accum_spp(rd_renderer_accum(se->r), &spp_min, &spp_mean);
	if (se->target_spp > 0 && spp_min >= (uint32_t)se->target_spp)
		return 1;
	if (se->target_seconds > 0 && se->render_s >= se->target_seconds)
		return 1;
	if (se->set.target_error > 0 && rd_renderer_converged(se->r))
		return 1; /* every adaptive tile met its share */
	return se->target_error > 0 && spp_min >= 4 && se->last_error > 0 &&
	       se->last_error <= se->target_error;
}

/* Whether the scheduler has nothing to do for it: a target reached, or
 * paused (se->mu). */
static int session_done(struct session *se)
{
	return se->paused || session_target_reached(se);
}

static void record_history(struct session *se)
{
	if (se->render_s < se->next_hist)
		return;
	se->next_hist = se->render_s + HISTORY_DT;
	if (se->nhist == HISTORY_N) { /* keep every other old point */
		for (int i = 0; i < HISTORY_N / 2; i++) {
			se->hist_t[i] = se->hist_t[2 * i];
			se->hist_e[i] = se->hist_e[2 * i];
		}
		se->nhist = HISTORY_N / 2;
	}
	se->hist_t[se->nhist] = se->render_s;
	se->hist_e[se->nhist] = se->last_error;
	se->nhist++;
}

/* Appends an applied edit to the session record (se->mu). Internal
 * edits are not client edits: a swap is logged as its object edit when it
 * arrives (geometry_edit), an overlay upload as a note. */
static void log_edit(struct session *se, const char *text)
{
	cJSON *j = cJSON_Parse(text);
	const cJSON *ty = j ? cJSON_GetObjectItemCaseSensitive(j, "type") : NULL;
	char *entry = NULL;
	if (!cJSON_IsString(ty) || ty->valuestring[0] == '_') {
		cJSON_Delete(j);
		return;
	}
	if (!strcmp(ty->valuestring, "camera")) {
		/* the whole camera after it, so a run of drags is one entry */
		const struct rd_camera *c = &se->scene->camera;
		const double *off = se->scene->world_offset;
		char buf[512];
		snprintf(buf, sizeof(buf),
			 "{\"type\":\"camera\",\"origin\":[%.9g,%.9g,%.9g],\"target\":[%.9g,%.9g,%.9g],"
			 "\"up\":[%.9g,%.9g,%.9g],\"vfov_deg\":%.9g,\"near_clip\":%.9g}",
			 c->origin.x + off[0], c->origin.y + off[1], c->origin.z + off[2],
			 c->target.x + off[0], c->target.y + off[1], c->target.z + off[2], c->up.x, c->up.y,
			 c->up.z, c->vfov_deg, c->near_clip);
		if (se->nlog && !strncmp(se->log[se->nlog - 1], "{\"type\":\"camera\"", 17)) {
			rd_free(se->log[--se->nlog]);
		}
		entry = rd_malloc(strlen(buf) + 1);
		if (entry)
			strcpy(entry, buf);
	} else {
		cJSON_DeleteItemFromObjectCaseSensitive(j, "id"); /* the client's ref */
		char *t = cJSON_PrintUnformatted(j);
		if (t) {
			entry = rd_malloc(strlen(t) + 1);
			if (entry)
				strcpy(entry, t);
			free(t);
		}
	}
	cJSON_Delete(j);
	if (!entry)
		return;
	if (se->nlog >= LOG_MAX) {
		se->log_truncated = 1;
		rd_free(entry);
		return;
	}
	if (se->nlog == se->caplog) {
		size_t nc = se->caplog ? 2 * se->caplog : 16;
		char **nl = rd_realloc(se->log, nc * sizeof(*nl));
		if (!nl) {
			rd_free(entry);
			se->log_truncated = 1;
			return;
		}
		se->log = nl;
		se->caplog = nc;
	}
	se->log[se->nlog++] = entry;
}

static void status_json(struct rd_service *s, struct session *se, char *buf, size_t cap);

/* Events and the status on every stream of the session (scheduler, se->mu
 * held): an event when the accumulation was reset, the session paused or
 * resumed, or a stop target reached; the status every STATUS_DT seconds.
 * A status waits while a subscriber's text queue is half full (a client
 * that does not read must not be closed for it); events need a little room
 * only. */
static void stream_text(struct rd_service *s, struct session *se)
{
	const char *ev[3];
	int nev = 0, done = session_target_reached(se);
	if (se->resets != se->ev_resets)
		ev[nev++] = "reset";
	if (se->paused != se->ev_paused)
		ev[nev++] = se->paused ? "paused" : "resumed";
	if (done && !se->ev_done)
		ev[nev++] = "done";
	se->ev_resets = se->resets;
	se->ev_paused = se->paused;
	se->ev_done = done;
	double now = rd_time_now();
	static char status[12288], msg[12352];
	int have_status = 0;
	for (int i = 0; i < se->nsubs; i++) {
		struct sub *sb = &se->subs[i];
		int room = rd_ws_conn_text_room(sb->conn);
		for (int k = 0; k < nev && room > 4; k++, room--) {
			snprintf(msg, sizeof(msg), "{\"type\":\"event\",\"event\":\"%s\",\"edit_seq\":%llu}",
				 ev[k], (unsigned long long)se->edit_seq);
			rd_ws_conn_send_text(sb->conn, msg);
		}
		if (now < sb->next_status || room <= RD_WS_MAX_TEXT_QUEUE / 2)
			continue;
		if (!have_status) {
			status_json(s, se, status, sizeof(status));
			snprintf(msg, sizeof(msg), "{\"type\":\"status\",\"status\":%s}", status);
			have_status = 1;
		}
		rd_ws_conn_send_text(sb->conn, msg);
		sb->next_status = now + STATUS_DT;
	}
}

static void tick_session(struct rd_service *s, struct session *se)
{
	char *edits[MAX_EDITS];
	int nedits;
	pthread_mutex_lock(&se->emu);
	nedits = se->nedits;
	memcpy(edits, se->edits, sizeof(edits[0]) * (size_t)nedits);
	se->nedits = 0;
	se->edit_seq_queued += (uint64_t)nedits;
	pthread_mutex_unlock(&se->emu);
	pthread_mutex_lock(&se->mu);
	/* edits first: a frame after this tick reflects them, and goes out at
	 * once whatever the subscriber's rate (edit-to-frame latency) */
	int edited = nedits > 0;
	for (int i = 0; i < nedits; i++) {
		if (apply_edit(s, se, edits[i], 0) == 0)
			log_edit(se, edits[i]);
		se->edit_seq++;
		rd_free(edits[i]);
	}
	if (edited) {
		pthread_mutex_lock(&se->emu);
		se->cam_snap = se->scene->camera;
		se->cam_w = se->set.width;
		se->cam_h = se->set.height;
		pthread_mutex_unlock(&se->emu);
	}
	if (edited)
		for (int i = 0; i < se->nsubs; i++)
			se->subs[i].next_t = 0;
	int done = session_done(se);
	int interacting = se->preview && rd_time_now() < se->interact_until;
	if (!done) {
		double t0 = rd_time_now();
		int allow = se->target_spp <= 0 ||
			    rd_renderer_passes(se->r) < (uint64_t)se->target_spp;
		/* full-size ticks in eighths: an edit waits for an eighth at most */
		if (interacting)
			rd_renderer_tick(se->preview, s->pool, allow);
		else
			rd_renderer_tick_part(se->r, s->pool, allow, (int)(se->ticks % RD_TICK_PARTS), RD_TICK_PARTS);
		double dt = rd_time_now() - t0;
		se->render_s += dt;
		se->tick_ms[se->nticks_timed++ % TICK_RING] = (float)(dt * 1e3);
		se->ticks++;
		s->ticks_total++;
		/* the error estimate, for stop targets and the history: a pass
		 * over the accumulation, so at most every eighth tick */
		if (!interacting && (se->ticks % RD_TICK_PARTS) == 0) {
			se->last_error = rd_accum_relmse_estimate(rd_renderer_accum(se->r));
			record_history(se);
		}
	}
	stream_text(s, se);
	/* frames for the subscribers that are due and not still sending */
	double now = rd_time_now();
	int mean_ready = 0;
	for (int i = 0; i < se->nsubs; i++) {
		struct sub *sb = &se->subs[i];
		if (now < sb->next_t || !rd_ws_conn_open(sb->conn))
			continue;
		if (rd_ws_conn_busy(sb->conn)) {
			sb->skipped++; /* a slow client: skip, never wait */
			continue;
		}
		if (!mean_ready) {
			session_mean(s, se, interacting);
			mean_ready = 1;
		}
		send_frame(s, se, sb, now, interacting);
	}
	/* forget subscribers whose connection ended */
	for (int i = 0; i < se->nsubs;) {
		if (!rd_ws_conn_open(se->subs[i].conn)) {
			rd_ws_conn_release(se->subs[i].conn);
			rd_framepack_enc_destroy(se->subs[i].enc);
			rd_free(se->subs[i].pix);
			se->subs[i] = se->subs[--se->nsubs];
		} else {
			i++;
		}
	}
	pthread_mutex_unlock(&se->mu);
}

static void *sched_main(void *arg)
{
	struct rd_service *s = arg;
	size_t rr = 0;
	for (;;) {
		pthread_mutex_lock(&s->mu);
		if (s->stop) {
			pthread_mutex_unlock(&s->mu);
			return NULL;
		}
		struct session *se = NULL;
		if (s->n) {
			se = s->sessions[rr++ % (size_t)s->n];
			se->refs++;
		}
		pthread_mutex_unlock(&s->mu);
		if (!se) {
			struct timespec ms = {0, 5000000};
			nanosleep(&ms, NULL);
			continue;
		}
		int w = __atomic_load_n(&se->weight, __ATOMIC_RELAXED);
		for (int k = 0; k < (w > 0 ? w : 1); k++)
			tick_session(s, se);
		/* a handler waiting for this session gets it before the next tick */
		for (int k = 0; k < 200 && __atomic_load_n(&se->waiters, __ATOMIC_RELAXED); k++) {
			struct timespec us = {0, 50000};
			nanosleep(&us, NULL);
		}
		/* a session with nothing to do must not spin the CPU */
		pthread_mutex_lock(&se->mu);
		int idle = session_done(se);
		pthread_mutex_unlock(&se->mu);
		session_put(s, se);
		if (idle) {
			struct timespec ms = {0, 2000000};
			nanosleep(&ms, NULL);
		}
	}
}

/* --- HTTP handlers (net workers) --- */

static const char *const debug_names[5] = {"none", "luminance", "luminance-display", "gamut",
					    "split"};

static int cmp_float(const void *a, const void *b)
{
	float x = *(const float *)a, y = *(const float *)b;
	return (x > y) - (x < y);
}

static void status_json(struct rd_service *s, struct session *se, char *buf, size_t cap)
{
	/* the error may quote what a client sent: keep it a plain JSON string */
	for (char *p = se->error; *p; p++)
		if (*p == '"' || *p == '\\' || (unsigned char)*p < 0x20)
			*p = '?';
	struct rd_render_counters c;
	uint32_t spp_min;
	double spp_mean;
	(void)s;
	rd_renderer_counters(se->r, &c);
	rd_accum_spp(rd_renderer_accum(se->r), &spp_min, &spp_mean);
	uint64_t rays = c.camera_rays + c.extension_rays + c.shadow_rays;
	double err = rd_accum_relmse_estimate(rd_renderer_accum(se->r));
	/* Monte Carlo error falls as 1 / samples, so as 1 / render time: the
	 * time to a target error is now * err / target (-1: no target) */
	double predicted = -1;
	if (se->target_error > 0 && err > 0 && se->render_s > 0)
		predicted = err <= se->target_error ? 0 : se->render_s * (err / se->target_error - 1);
	size_t k = (size_t)snprintf(
		buf, cap,
		"{\"id\":\"%s\",\"width\":%d,\"height\":%d,\"spp\":{\"min\":%u,\"mean\":%.4f},"
		"\"target_spp\":%d,\"target_error\":%g,\"target_seconds\":%g,\"done\":%s,"
		"\"paused\":%s,\"seconds\":%.4f,\"rays_per_second\":%.1f,"
		"\"relmse_estimate\":%.6g,\"predicted_seconds_to_target\":%g,\"nan_inf_dropped\":%llu,\"ticks\":%llu,\"edit_seq\":%llu,"
		"\"resets\":%llu,\"weight\":%d,\"bloom\":%g,\"debug_view\":\"%s\","
		"\"max_bounces\":%d,\"bounces_per_tick\":%d,\"display\":\"%s\",\"exposure_stops\":%g,\"last_edit_error\":\"%s\",",
		se->id, se->set.width, se->set.height, spp_min, spp_mean, se->target_spp,
		se->target_error, se->target_seconds, session_target_reached(se) ? "true" : "false",
		se->paused ? "true" : "false", se->render_s, se->render_s > 0 ? rays / se->render_s : 0.0,
		err, predicted, (unsigned long long)c.nan_inf_dropped, (unsigned long long)se->ticks,
		(unsigned long long)se->edit_seq, (unsigned long long)se->resets, se->weight,
		se->bloom, debug_names[se->debug_view >= 0 && se->debug_view < 5 ? se->debug_view : 0],
		se->set.max_bounces, se->set.bounces_per_tick, rd_display_name(se->display), se->exposure_stops, se->error);
	/* the display settings, HDR10 metadata, overlay and resolution scale */
	struct rd_display_params dp;
	struct rd_hdrmeta m;
	const struct rd_accum *ra = rd_renderer_accum(se->r);
	session_display_params(se, se->display, 1.0, &dp);
	session_mastering(se, se->display, &m);
	if (k < cap)
		k += (size_t)snprintf(
			buf + k, cap - k,
			"\"regen\":\"%s\",\"y_min\":%g,\"y_max\":%g,\"blue_fix\":%g,\"remap\":",
			se->set.regen == RD_REGEN_SYNC ? "sync" : "continuous", dp.y_min, dp.y_max,
			se->blue_fix);
	if (k < cap)
		k += (size_t)(se->remap ? snprintf(buf + k, cap - k,
						   "{\"primaries\":[[%g,%g],[%g,%g],[%g,%g]],\"white\":[%g,%g]},",
						   se->remap_to.rx, se->remap_to.ry, se->remap_to.gx,
						   se->remap_to.gy, se->remap_to.bx, se->remap_to.by,
						   se->remap_to.wx, se->remap_to.wy)
					: snprintf(buf + k, cap - k, "null,"));
	if (k < cap)
		k += (size_t)snprintf(
			buf + k, cap - k,
			"\"hdr10\":{\"primaries\":[[%g,%g],[%g,%g],[%g,%g]],\"white\":[%g,%g],"
			"\"max_nits\":%g,\"min_nits\":%g,\"max_cll\":%.1f,\"max_fall\":%.1f},"
			"\"overlay\":%s,\"overlay_nits\":%g,\"resolution_scale\":%g,"
			"\"render_width\":%d,\"render_height\":%d,\"adaptive\":%s,"
			"\"active_fraction\":%.4f,",
			m.mastering.rx, m.mastering.ry, m.mastering.gx, m.mastering.gy, m.mastering.bx,
			m.mastering.by, m.mastering.wx, m.mastering.wy, m.max_lum, m.min_lum, se->last_cll,
			se->last_fall, se->overlay ? "true" : "false", se->overlay_nits, se->res_scale,
			ra->width, ra->height, se->adaptive ? "true" : "false",
			rd_renderer_active_fraction(se->r));
	/* tick times of the last TICK_RING ticks and what the kernels simulate */
	float tk[TICK_RING];
	size_t nt = se->nticks_timed < TICK_RING ? (size_t)se->nticks_timed : TICK_RING;
	memcpy(tk, se->tick_ms, nt * sizeof(float));
	qsort(tk, nt, sizeof(float), cmp_float);
	struct rd_scene_features f;
	char feat[4096];
	rd_scene_features(se->scene, &f);
	rd_scene_features_json(&f, feat, sizeof(feat));
	if (k < cap)
		k += (size_t)snprintf(buf + k, cap - k,
				      "\"tick_ms\":{\"n\":%zu,\"p50\":%.3f,\"p95\":%.3f,\"max\":%.3f},"
				      "\"features\":%s,\"subscribers\":[",
				      nt, nt ? tk[nt / 2] : 0.0, nt ? tk[(nt * 95) / 100 < nt ? (nt * 95) / 100 : nt - 1] : 0.0,
				      nt ? tk[nt - 1] : 0.0, feat);
	for (int i = 0; i < se->nsubs && k < cap; i++) {
		struct rd_ws_conn_stats st;
		rd_ws_conn_stats(se->subs[i].conn, &st);
		k += (size_t)snprintf(buf + k, cap - k,
				      "%s{\"display\":\"%s\",\"format\":\"%s\",\"frames\":%llu,"
				      "\"frames_sent\":%llu,\"frames_dropped\":%llu,\"ticks_skipped\":%llu,"
				      "\"bytes_sent\":%llu}",
				      i ? "," : "", rd_display_name(se->subs[i].display),
				      rd_frame_format_name(se->subs[i].fmt),
				      (unsigned long long)se->subs[i].seq, (unsigned long long)st.frames_sent,
				      (unsigned long long)st.frames_dropped,
				      (unsigned long long)se->subs[i].skipped,
				      (unsigned long long)st.bytes_sent);
	}
	if (k < cap)
		snprintf(buf + k, cap - k, "]}");
}

static void create_session(struct rd_service *s, const struct rd_http_request *req,
			   struct rd_http_response *res)
{
	struct rd_error err = {0};
	cJSON *j = req->body_len ? cJSON_ParseWithLength(req->body, req->body_len) : cJSON_CreateObject();
	struct session *se = NULL;
	enum rd_status st;

	if (s->cfg.server_token && !req->token[0]) {
		rd_http_respond_error(res, 401, "no_token", "creating sessions needs the server token "
				      "(Authorization: Bearer)");
		goto out;
	}
	if (s->cfg.server_token && !token_eq(req->token, s->cfg.server_token)) {
		rd_http_respond_error(res, 403, "bad_token", "the server token does not match");
		goto out;
	}
	if (!cJSON_IsObject(j)) {
		rd_http_respond_error(res, 400, "bad_json", "the body must be a JSON object");
		goto out;
	}
	const cJSON *scene = cJSON_GetObjectItemCaseSensitive(j, "scene");
	cJSON *def = NULL;
	if (!scene && s->cfg.default_scene)
		scene = def = cJSON_CreateString(s->cfg.default_scene);
	if (!scene) {
		cJSON_Delete(def);
		rd_http_respond_error(res, 400, "bad_request", "scene: required");
		goto out;
	}
	se = rd_calloc(1, sizeof(*se));
	if (!se) {
		cJSON_Delete(def);
		rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
		goto out;
	}
	pthread_mutex_init(&se->mu, NULL);
	pthread_mutex_init(&se->emu, NULL);
	pthread_mutex_init(&se->geo_mu, NULL);
	se->refs = 1;
	st = load_scene(s, scene, &se->scene, &err);
	cJSON_Delete(def);
	if (st) {
		rd_http_respond_error(res, st == RD_ERR_NOMEM ? 503 : 400, status_code_name(st), "%s",
				      err.msg);
		goto fail;
	}
	if (se->scene->ntriangles > (size_t)s->cfg.max_triangles) {
		rd_http_respond_error(res, 400, "too_large", "the scene has %zu triangles, over the cap "
				      "of %d (--max-triangles)", se->scene->ntriangles, s->cfg.max_triangles);
		goto fail;
	}
	rd_render_settings_default(&se->set);
	se->set.width = se->scene->width ? se->scene->width : 640;
	se->set.height = se->scene->height ? se->scene->height : 360;
	se->set.regen = RD_REGEN_CONTINUOUS; /* even progress, no pass tails */
	se->set.aovs = 1; /* first-hit AOVs for frame.exr */
	/* the scene's render section (max_bounces, spp), as rayd render
	 * takes it; the create's fields override it. Capped at the create's
	 * ranges (the scene format allows more) */
	if (se->scene->max_bounces != RD_SCENE_UNSET)
		se->set.max_bounces = se->scene->max_bounces > 1024 ? 1024 : se->scene->max_bounces;
	const cJSON *wv = cJSON_GetObjectItemCaseSensitive(j, "width");
	const cJSON *hv = cJSON_GetObjectItemCaseSensitive(j, "height");
	const cJSON *spp = cJSON_GetObjectItemCaseSensitive(j, "spp");
	if ((wv && !int_in(wv, 1, 16384)) || (hv && !int_in(hv, 1, 16384)) ||
	    (spp && !int_in(spp, 0, 1e7))) {
		rd_http_respond_error(res, 400, "bad_request",
				      "width and height integers 1..16384, spp 0..1e7 (0: no target)");
		goto fail;
	}
	if (wv)
		se->set.width = wv->valueint;
	if (hv)
		se->set.height = hv->valueint;
	if ((long)se->set.width * se->set.height > (long)s->cfg.max_pixels) {
		rd_http_respond_error(res, 400, "too_large", "%dx%d is over the %d-pixel cap",
				      se->set.width, se->set.height, s->cfg.max_pixels);
		goto fail;
	}
	se->target_spp = spp ? spp->valueint : se->scene->spp > 10000000 ? 10000000 : se->scene->spp;
	/* optional render settings, as a render edit takes them, and the seed */
	char why[160];
	if (parse_render_settings(j, 1, &se->set, why, sizeof(why))) {
		rd_http_respond_error(res, 400, "bad_request", "%s", why);
		goto fail;
	}
	se->mean = rd_malloc(3 * sizeof(float) * (size_t)se->set.width * (size_t)se->set.height);
	if (!se->mean || (st = rd_accel_build(s->dev, se->scene, &se->accel, &err)) ||
	    remake_renderers(se, &se->set, 1.0, &err)) {
		rd_http_respond_error(res, 503, "internal", "%s", se->mean ? err.msg : "out of memory");
		goto fail;
	}
	se->spec = rd_malloc(req->body_len + 3);
	if (se->spec) {
		memcpy(se->spec, req->body_len ? req->body : "{}", req->body_len ? req->body_len : 2);
		se->spec[req->body_len ? req->body_len : 2] = '\0';
	}
	se->cam_snap = se->scene->camera;
	se->cam_w = se->set.width;
	se->cam_h = se->set.height;
	se->weight = 1;
	se->overlay_nits = 200;
	se->mdcv_min = -1;
	se->adaptive = 1;
	const cJSON *wt = cJSON_GetObjectItemCaseSensitive(j, "weight");
	if (wt && (!cJSON_IsNumber(wt) || wt->valuedouble < 1 || wt->valuedouble > 16 ||
		   wt->valuedouble != floor(wt->valuedouble))) {
		rd_http_respond_error(res, 400, "bad_request", "weight: an integer 1..16");
		goto fail;
	}
	if (wt)
		se->weight = wt->valueint;
	se->created = rd_time_now();
	random_hex(se->id, 12);
	random_hex(se->token, 32);
	pthread_mutex_lock(&s->mu);
	if (s->n >= s->cfg.max_sessions) {
		pthread_mutex_unlock(&s->mu);
		rd_http_respond_error(res, 503, "too_many_sessions", "%d sessions at most",
				      s->cfg.max_sessions);
		goto fail;
	}
	s->sessions[s->n++] = se;
	pthread_mutex_unlock(&s->mu);
	char out[256];
	snprintf(out, sizeof(out), "{\"id\":\"%s\",\"token\":\"%s\",\"width\":%d,\"height\":%d}",
		 se->id, se->token, se->set.width, se->set.height);
	rd_http_respond_json(res, 201, out);
	cJSON_Delete(j);
	return;
fail:
	session_free(se);
out:
	cJSON_Delete(j);
}

static void delete_session(struct rd_service *s, struct session *se, struct rd_http_response *res)
{
	int found = 0;
	pthread_mutex_lock(&s->mu);
	for (int i = 0; i < s->n; i++)
		if (s->sessions[i] == se) {
			s->sessions[i] = s->sessions[--s->n];
			found = 1;
		}
	if (found)
		se->refs--; /* the table's */
	pthread_mutex_unlock(&s->mu);
	rd_http_respond_json(res, 200, "{\"deleted\":true}");
}

/* GET .../record: {"create": the create request as given, "edits": [the
 * edits applied, in order], "truncated": bool, "seed", "edit_seq"} —
 * enough to make the session again (POST the create, then the edits). */
static void session_record(struct session *se, struct rd_http_response *res)
{
	lock_for_handler(se);
	size_t cap = 256 + (se->spec ? strlen(se->spec) : 2);
	for (size_t i = 0; i < se->nlog; i++)
		cap += strlen(se->log[i]) + 1;
	char *out = rd_malloc(cap);
	if (!out) {
		pthread_mutex_unlock(&se->mu);
		rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
		return;
	}
	size_t k = (size_t)snprintf(out, cap, "{\"create\":%s,\"edits\":[", se->spec ? se->spec : "{}");
	for (size_t i = 0; i < se->nlog; i++)
		k += (size_t)snprintf(out + k, cap - k, "%s%s", i ? "," : "", se->log[i]);
	snprintf(out + k, cap - k, "],\"truncated\":%s,\"seed\":%u,\"edit_seq\":%llu}",
		 se->log_truncated ? "true" : "false", se->set.seed, (unsigned long long)se->edit_seq);
	pthread_mutex_unlock(&se->mu);
	rd_http_respond_json(res, 200, out);
	rd_free(out);
}

/* Answers with the file at path (then removed), or the error of the
 * export that should have written it. */
static void respond_file(struct rd_http_response *res, const char *path, enum rd_status st,
			 const struct rd_error *err, const char *type)
{
	FILE *f = st ? NULL : fopen(path, "rb");
	if (f) {
		fseek(f, 0, SEEK_END);
		long n = ftell(f);
		fseek(f, 0, SEEK_SET);
		res->body = rd_malloc(n > 0 ? (size_t)n : 1);
		if (res->body && n > 0 && fread(res->body, 1, (size_t)n, f) == (size_t)n) {
			res->len = (size_t)n;
			res->status = 200;
			snprintf(res->content_type, sizeof(res->content_type), "%s", type);
		}
		fclose(f);
	}
	unlink(path);
	if (res->status != 200)
		rd_http_respond_error(res, 500, "internal", "%s", st ? err->msg : "cannot read the file");
}

static void frame_png(struct rd_service *s, struct session *se, const struct rd_http_request *req,
		      struct rd_http_response *res)
{
	enum rd_display d = se->display;
	const char *dn = rd_http_arg(req, "display");
	struct rd_error err;
	char path[] = "/tmp/rayd-frame-XXXXXX";
	if (dn && rd_display_parse(dn, &d) != 0) {
		rd_http_respond_error(res, 400, "bad_request", "display: unknown display %.60s", dn);
		return;
	}
	if (d == RD_DISPLAY_SCRGB) {
		rd_http_respond_error(res, 400, "bad_request", "scrgb is linear light: ask for frame.exr");
		return;
	}
	int fd = mkstemp(path);
	if (fd < 0) {
		rd_http_respond_error(res, 500, "internal", "no temporary file");
		return;
	}
	close(fd);
	lock_for_handler(se);
	session_mean(s, se, 0);
	float scale = rd_camera_exposure_scale(&se->scene->camera) * (float)exp2(se->exposure_stops);
	struct rd_display_params dp;
	struct rd_hdrmeta m;
	session_display_params(se, d, scale, &dp);
	session_mastering(se, d, &m);
	struct rd_png_export x = {&dp, se->overlay, se->overlay_nits, &m};
	enum rd_status st = rd_session_write_png_ex(path, se->mean, se->set.width, se->set.height,
						    se->scene->space, &x, &err);
	pthread_mutex_unlock(&se->mu);
	respond_file(res, path, st, &err, "image/png");
}

/* GET .../frame.exr: the linear mean at the render's own size, in the
 * rendering space (chromaticities attribute), with spp, variance.R/G/B of
 * the mean and the first-hit AOVs albedo.R/G/B, normal.X/Y/Z, depth.Z. */
static void frame_exr(struct session *se, struct rd_http_response *res)
{
	char path[] = "/tmp/rayd-frame-XXXXXX";
	struct rd_error err = {0};
	enum rd_status st = RD_OK;
	int fd = mkstemp(path);
	if (fd < 0) {
		rd_http_respond_error(res, 500, "internal", "no temporary file");
		return;
	}
	close(fd);
	lock_for_handler(se);
	const struct rd_accum *a = rd_renderer_accum(se->r);
	int w = a->width, h = a->height;
	size_t n = (size_t)w * (size_t)h;
	float *buf = rd_malloc(14 * n * sizeof(float));
	if (!buf) {
		pthread_mutex_unlock(&se->mu);
		unlink(path);
		rd_http_respond_error(res, 503, "out_of_memory", "out of memory for the EXR");
		return;
	}
	float *mean = buf, *var = buf + 3 * n, *spp = buf + 6 * n, *aov = buf + 7 * n;
	rd_accum_mean(a, mean);
	rd_accum_variance_of_mean(a, var);
	for (size_t i = 0; i < n; i++)
		spp[i] = (float)a->count[i];
	int nch = 7;
	struct rd_exr_channel ch[14] = {
		{"R", mean + 0, 3, 3 * (size_t)w}, {"G", mean + 1, 3, 3 * (size_t)w},
		{"B", mean + 2, 3, 3 * (size_t)w}, {"spp", spp, 1, (size_t)w},
		{"variance.R", var + 0, 3, 3 * (size_t)w}, {"variance.G", var + 1, 3, 3 * (size_t)w},
		{"variance.B", var + 2, 3, 3 * (size_t)w}};
	if (a->aov) {
		static const char *names[7] = {"albedo.R", "albedo.G", "albedo.B", "normal.X",
					       "normal.Y", "normal.Z", "depth.Z"};
		rd_accum_aovs(a, aov, aov + 3 * n, aov + 6 * n);
		for (int c = 0; c < 7; c++) {
			const float *base = c < 3 ? aov + c : c < 6 ? aov + 3 * n + (c - 3) : aov + 6 * n;
			size_t ps = c < 6 ? 3 : 1;
			ch[nch++] = (struct rd_exr_channel){names[c], base, ps, ps * (size_t)w};
		}
	}
	const struct rd_primaries *pr = rd_color_space_primaries(se->scene->space);
	struct rd_chromaticities chroma = {(float)pr->rx, (float)pr->ry, (float)pr->gx,
					   (float)pr->gy, (float)pr->bx, (float)pr->by,
					   (float)pr->wx, (float)pr->wy};
	uint32_t spp_min;
	double spp_mean;
	char receipt[256];
	rd_accum_spp(a, &spp_min, &spp_mean);
	snprintf(receipt, sizeof(receipt),
		 "{\"session\":\"%s\",\"spp_min\":%u,\"spp_mean\":%.3f,\"seed\":%u,"
		 "\"max_bounces\":%d,\"seconds\":%.3f,\"relmse_estimate\":%.6g}",
		 se->id, spp_min, spp_mean, se->set.seed, se->set.max_bounces, se->render_s,
		 rd_accum_relmse_estimate(a));
	pthread_mutex_unlock(&se->mu);
	struct rd_exr_attr attrs[2] = {{"software", "rayd " RD_VERSION}, {"rayd.receipt", receipt}};
	st = rd_exr_write_attrs(path, w, h, ch, nch, &chroma, attrs, 2, &err);
	rd_free(buf);
	respond_file(res, path, st, &err, "image/x-exr");
}

static void probe(struct session *se, const struct rd_http_request *req,
		  struct rd_http_response *res)
{
	const char *xs = rd_http_arg(req, "x"), *ys = rd_http_arg(req, "y");
	char *e1, *e2;
	long x = xs ? strtol(xs, &e1, 10) : -1, y = ys ? strtol(ys, &e2, 10) : -1;
	if (!xs || !ys || *e1 || *e2 || x < 0 || y < 0 || x >= se->set.width || y >= se->set.height) {
		rd_http_respond_error(res, 400, "bad_request", "x and y: a pixel inside %dx%d",
				      se->set.width, se->set.height);
		return;
	}
	char out[512];
	lock_for_handler(se);
	const struct rd_accum *a = rd_renderer_accum(se->r);
	/* at a resolution scale: the render pixel under the output pixel */
	size_t i = (size_t)(y * a->height / se->set.height) * (size_t)a->width +
		   (size_t)(x * a->width / se->set.width);
	double k = a->count[i], m[3], sd[3];
	for (int c = 0; c < 3; c++) {
		m[c] = k ? a->sum[3 * i + c] / k : 0;
		double v = k > 1 ? (a->sumsq[3 * i + c] - k * m[c] * m[c]) / (k - 1) / k : 0;
		sd[c] = sqrt(v > 0 ? v : 0);
	}
	double lum = rd_color_luminance(se->scene->space, rd_v3((float)m[0], (float)m[1], (float)m[2]));
	pthread_mutex_unlock(&se->mu);
	snprintf(out, sizeof(out),
		 "{\"x\":%ld,\"y\":%ld,\"radiance\":[%.6g,%.6g,%.6g],\"luminance_nits\":%.6g,"
		 "\"samples\":%.0f,\"standard_error\":[%.6g,%.6g,%.6g]}",
		 x, y, m[0], m[1], m[2], lum, k, sd[0], sd[1], sd[2]);
	rd_http_respond_json(res, 200, out);
}

/* PUT .../overlay: a PNG (8-bit RGB or RGBA, the session's size) decoded
 * here on the net worker and handed to the scheduler as "_overlay";
 * DELETE removes it. 202 with the edit's sequence. */
static void overlay_upload(struct session *se, const struct rd_http_request *req,
			   struct rd_http_response *res)
{
	struct overlay_up *u = rd_calloc(1, sizeof(*u));
	struct rd_error err = {0};
	if (!u) {
		rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
		return;
	}
	if (!strcmp(req->method, "PUT")) {
		char path[] = "/tmp/rayd-overlay-XXXXXX";
		int fd = mkstemp(path);
		int ok = fd >= 0 && req->body_len > 0 &&
			 write(fd, req->body, req->body_len) == (ssize_t)req->body_len;
		if (fd >= 0)
			close(fd);
		enum rd_status st = ok ? rd_png_read_rgba8(path, &u->rgba, &u->w, &u->h, &err) : RD_ERR_IO;
		if (fd >= 0)
			unlink(path);
		if (st) {
			rd_free(u);
			rd_http_respond_error(res, 400, "bad_overlay", "the body must be an 8-bit PNG%s%.200s",
					      err.msg[0] ? ": " : "", err.msg);
			return;
		}
		pthread_mutex_lock(&se->emu);
		int w = se->cam_w, h = se->cam_h;
		pthread_mutex_unlock(&se->emu);
		if (u->w != w || u->h != h) {
			rd_http_respond_error(res, 400, "bad_overlay", "the overlay is %dx%d, the session "
					      "%dx%d", u->w, u->h, w, h);
			rd_free(u->rgba);
			rd_free(u);
			return;
		}
	}
	pthread_mutex_lock(&se->emu);
	if (se->ov_ready) {
		rd_free(se->ov_ready->rgba);
		rd_free(se->ov_ready);
	}
	se->ov_ready = u;
	pthread_mutex_unlock(&se->emu);
	uint64_t seq = queue_edit(se, "{\"type\":\"_overlay\"}");
	char out[96];
	snprintf(out, sizeof(out), "{\"edit_seq\":%llu}", (unsigned long long)seq);
	if (seq)
		rd_http_respond_json(res, 202, out);
	else
		rd_http_respond_error(res, 429, "too_many_edits", "%d edits queued", MAX_EDITS);
}

/* A geometry edit on a net worker: the object's vertices moved in the
 * builder's copy of the geometry, a new BVH built from it while the
 * session keeps rendering the old one, then a "_swap" edit queued for the
 * scheduler. Returns the swap's edit sequence, or 0 with *why set. */
static uint64_t geometry_edit(struct rd_service *s, struct session *se, const char *text,
			      const char **why)
{
	cJSON *j = cJSON_Parse(text);
	const cJSON *id = j ? cJSON_GetObjectItemCaseSensitive(j, "id") : NULL;
	struct rd_xform x;
	uint64_t seq = 0;
	struct rd_error err;
	*why = "internal";
	pthread_mutex_lock(&se->geo_mu);
	const struct rd_scene *scn = se->scene; /* geometry fields: only swaps change them */
	size_t n3 = 3 * scn->nvertices;
	long oi = -1;
	for (size_t k = 0; cJSON_IsString(id) && k < scn->nobjects; k++)
		if (!strcmp(scn->objects[k].name, id->valuestring))
			oi = (long)k;
	if (oi < 0)
		goto out;
	if (!se->geo_pos) {
		lock_for_handler(se);
		se->geo_pos = rd_malloc(n3 * sizeof(float));
		if (se->geo_pos)
			memcpy(se->geo_pos, scn->positions, n3 * sizeof(float));
		pthread_mutex_unlock(&se->mu);
		if (!se->geo_pos)
			goto out;
	}
	/* about the object's bounds centre unless a pivot is given */
	rd_vec3 lo, hi;
	rd_scene_object_bounds(scn, (size_t)oi, se->geo_pos, &lo, &hi);
	if (object_xform(j, scn->world_offset, rd_v3_scale(rd_v3_add(lo, hi), 0.5f), &x) != 0)
		goto out;
	/* the builder's copy moves now; a refused build puts it back */
	float *undo = rd_malloc(n3 * sizeof(float));
	if (!undo)
		goto out;
	memcpy(undo, se->geo_pos, n3 * sizeof(float));
	rd_scene_object_transform(scn, (size_t)oi, &x, se->geo_pos);
	struct geo_swap *g = rd_calloc(1, sizeof(*g));
	float *pos = rd_malloc(n3 * sizeof(float));
	if (!g || !pos) {
		rd_free(g);
		rd_free(pos);
		memcpy(se->geo_pos, undo, n3 * sizeof(float));
		rd_free(undo);
		goto out;
	}
	memcpy(pos, se->geo_pos, n3 * sizeof(float));
	/* the BVH of the new positions: a shallow view of the scene, whose
	 * other fields accel.c only reads */
	struct rd_scene view = *scn;
	view.positions = pos;
	if (rd_accel_build(s->dev, &view, &g->accel, &err) != RD_OK) {
		rd_free(g);
		rd_free(pos);
		memcpy(se->geo_pos, undo, n3 * sizeof(float));
		rd_free(undo);
		goto out;
	}
	g->positions = pos;
	pthread_mutex_lock(&se->emu);
	if (se->ready) { /* an older build not yet taken: this one holds its geometry */
		if (se->ready->nmoves >= GEO_MOVES) {
			pthread_mutex_unlock(&se->emu);
			rd_accel_release(g->accel);
			rd_free(pos);
			rd_free(g);
			/* undo this move in the builder's geometry */
			memcpy(se->geo_pos, undo, n3 * sizeof(float));
			rd_free(undo);
			*why = "too_many_edits";
			goto out;
		}
		g->nmoves = se->ready->nmoves;
		memcpy(g->object, se->ready->object, sizeof(g->object));
		memcpy(g->x, se->ready->x, sizeof(g->x));
		rd_free(se->ready->positions);
		rd_accel_release(se->ready->accel);
		rd_free(se->ready);
	}
	rd_free(undo);
	g->object[g->nmoves] = (size_t)oi;
	g->x[g->nmoves] = x;
	g->nmoves++;
	se->ready = g;
	pthread_mutex_unlock(&se->emu);
	seq = queue_edit(se, "{\"type\":\"_swap\"}");
	if (!seq) {
		*why = "too_many_edits";
	} else {
		lock_for_handler(se);
		log_edit(se, text);
		pthread_mutex_unlock(&se->mu);
	}
out:
	pthread_mutex_unlock(&se->geo_mu);
	cJSON_Delete(j);
	return seq;
}

/* A file under the web root: "/" is index.html; no "..", no escape by
 * symlinks, regular files of at most 32 MiB; the type from the extension. */
static void serve_static(struct rd_service *s, const char *path, struct rd_http_response *res)
{
	static const struct {
		const char *ext, *type;
	} types[] = {{".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
		     {".mjs", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
		     {".json", "application/json"}, {".wasm", "application/wasm"},
		     {".png", "image/png"}, {".svg", "image/svg+xml"}, {".ico", "image/x-icon"}};
	char full[PATH_MAX * 2], real[PATH_MAX];
	struct stat st;

	if (strstr(path, "..") || strchr(path, '\\') || path[0] != '/') {
		rd_http_respond_error(res, 400, "bad_request", "bad path");
		return;
	}
	snprintf(full, sizeof(full), "%s%s", s->web_root, strcmp(path, "/") ? path : "/index.html");
	size_t rl = strlen(s->web_root);
	if (!realpath(full, real) || strncmp(real, s->web_root, rl) != 0 || real[rl] != '/' ||
	    stat(real, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > (32 << 20)) {
		rd_http_respond_error(res, 404, "not_found", "no file %s", path);
		return;
	}
	FILE *f = fopen(real, "rb");
	res->body = rd_malloc(st.st_size ? (size_t)st.st_size : 1);
	if (!f || !res->body || fread(res->body, 1, (size_t)st.st_size, f) != (size_t)st.st_size) {
		if (f)
			fclose(f);
		rd_http_respond_error(res, 500, "internal", "cannot read %s", path);
		return;
	}
	fclose(f);
	res->len = (size_t)st.st_size;
	res->status = 200;
	snprintf(res->content_type, sizeof(res->content_type), "application/octet-stream");
	const char *dot = strrchr(real, '.');
	for (size_t i = 0; dot && i < sizeof(types) / sizeof(types[0]); i++)
		if (!strcmp(dot, types[i].ext))
			snprintf(res->content_type, sizeof(res->content_type), "%s", types[i].type);
}

static void route(void *ctx, const struct rd_http_request *req, struct rd_http_response *res)
{
	struct rd_service *s = ctx;
	char id[64] = "", rest[64] = "";
	const char *p = req->path;

	if (s->web_root[0] && strcmp(req->method, "GET") == 0 && strncmp(p, "/api/", 5) != 0 &&
	    strcmp(p, "/healthz") != 0 && strcmp(p, "/metrics") != 0) {
		serve_static(s, p, res);
		return;
	}
	if (strcmp(p, "/") == 0) {
		/* without a web root: a page that says where the API is */
		rd_http_respond_json(res, 200,
				     "<!doctype html><meta charset=utf-8><title>rayd</title>"
				     "<h1>rayd " RD_VERSION "</h1><p>The render service is running. "
				     "Create a session with <code>POST /api/v1/sessions</code> "
				     "and stream it from <code>/api/v1/sessions/{id}/stream</code> "
				     "(protocol/PROTOCOL.md); <a href=/healthz>/healthz</a>, "
				     "<a href=/metrics>/metrics</a>.</p>");
		snprintf(res->content_type, sizeof(res->content_type), "text/html; charset=utf-8");
		return;
	}
	if (strcmp(p, "/healthz") == 0) {
		rd_http_respond_json(res, 200, "{\"status\":\"ok\",\"version\":\"" RD_VERSION "\"}");
		return;
	}
	if (strcmp(p, "/metrics") == 0) {
		char out[1024];
		pthread_mutex_lock(&s->mu);
		snprintf(out, sizeof(out),
			 "# HELP rayd_sessions Sessions open.\n# TYPE rayd_sessions gauge\nrayd_sessions %d\n"
			 "# HELP rayd_ticks_total Ticks rendered.\n# TYPE rayd_ticks_total counter\n"
			 "rayd_ticks_total %llu\n# HELP rayd_frames_total Frames sent to subscribers.\n"
			 "# TYPE rayd_frames_total counter\nrayd_frames_total %llu\n"
			 "# HELP rayd_frames_dropped_total Frames replaced before a slow subscriber took them.\n"
			 "# TYPE rayd_frames_dropped_total counter\nrayd_frames_dropped_total %llu\n",
			 s->n, (unsigned long long)s->ticks_total, (unsigned long long)s->frames_total,
			 (unsigned long long)s->drops_total);
		pthread_mutex_unlock(&s->mu);
		rd_http_respond_json(res, 200, out);
		snprintf(res->content_type, sizeof(res->content_type), "text/plain; version=0.0.4");
		return;
	}
	if (strcmp(p, "/api/v1/sessions") == 0) {
		if (!strcmp(req->method, "POST")) {
			create_session(s, req, res);
		} else if (!strcmp(req->method, "GET")) {
			char out[64 * 40] = "{\"sessions\":[";
			size_t k = strlen(out);
			pthread_mutex_lock(&s->mu);
			for (int i = 0; i < s->n; i++)
				k += (size_t)snprintf(out + k, sizeof(out) - k, "%s\"%s\"", i ? "," : "",
						      s->sessions[i]->id);
			pthread_mutex_unlock(&s->mu);
			snprintf(out + k, sizeof(out) - k, "]}");
			rd_http_respond_json(res, 200, out);
		} else {
			rd_http_respond_error(res, 405, "method_not_allowed", "%s %s", req->method, p);
		}
		return;
	}
	if (sscanf(p, "/api/v1/sessions/%63[^/]/%63s", id, rest) < 1 ||
	    strncmp(p, "/api/v1/sessions/", 17) != 0) {
		rd_http_respond_error(res, 404, "not_found", "no route %s", p);
		return;
	}
	struct session *se = session_get(s, id, req->token, res);
	if (!se)
		return;
	if (!rest[0] && !strcmp(req->method, "GET")) {
		char out[12288];
		lock_for_handler(se);
		status_json(s, se, out, sizeof(out));
		pthread_mutex_unlock(&se->mu);
		rd_http_respond_json(res, 200, out);
	} else if (!rest[0] && !strcmp(req->method, "DELETE")) {
		delete_session(s, se, res);
	} else if (!strcmp(rest, "edits") && !strcmp(req->method, "POST")) {
		cJSON *j = cJSON_ParseWithLength(req->body, req->body_len);
		char why[256];
		if (!cJSON_IsObject(j)) {
			rd_http_respond_error(res, 400, "bad_json", "an edit is a JSON object");
		} else if (check_edit(s, se, req->body, why, sizeof(why)) == 0 &&
			   cJSON_IsString(cJSON_GetObjectItemCaseSensitive(j, "type")) &&
			   !strcmp(cJSON_GetObjectItemCaseSensitive(j, "type")->valuestring, "object")) {
			const char *code;
			uint64_t seq = geometry_edit(s, se, req->body, &code);
			char out[96];
			snprintf(out, sizeof(out), "{\"edit_seq\":%llu}", (unsigned long long)seq);
			/* codes as literals: tests/service/codes_test.py collects
			 * them for the schema */
			if (seq)
				rd_http_respond_json(res, 202, out);
			else if (!strcmp(code, "too_many_edits"))
				rd_http_respond_error(res, 429, "too_many_edits", "the edit queue (%d) or the "
						      "geometry swap (%d moves) is full", MAX_EDITS, GEO_MOVES);
			else
				rd_http_respond_error(res, 500, "internal", "the geometry edit could not be built");
		} else if (check_edit(s, se, req->body, why, sizeof(why))) {
			rd_http_respond_error(res, 400, "bad_edit", "%s", why + (strncmp(why, "bad_edit: ", 10) ? 0 : 10));
		} else {
			uint64_t seq = queue_edit(se, req->body);
			char out[96];
			snprintf(out, sizeof(out), "{\"edit_seq\":%llu}", (unsigned long long)seq);
			if (seq)
				rd_http_respond_json(res, 202, out);
			else
				rd_http_respond_error(res, 429, "too_many_edits", "%d edits queued", MAX_EDITS);
		}
		cJSON_Delete(j);
	} else if (!strcmp(rest, "overlay") &&
		   (!strcmp(req->method, "PUT") || !strcmp(req->method, "DELETE"))) {
		overlay_upload(se, req, res);
	} else if (!strcmp(rest, "record") && !strcmp(req->method, "GET")) {
		session_record(se, res);
	} else if (!strcmp(rest, "frame.exr") && !strcmp(req->method, "GET")) {
		frame_exr(se, res);
	} else if (!strcmp(rest, "frame.png") && !strcmp(req->method, "GET")) {
		frame_png(s, se, req, res);
	} else if (!strcmp(rest, "history") && !strcmp(req->method, "GET")) {
		/* error vs render time: relMSE falls as 1/t once converging */
		size_t cap = 64 + 48 * HISTORY_N;
		char *out = rd_malloc(cap);
		if (!out) {
			rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
		} else {
			lock_for_handler(se);
			size_t k = (size_t)snprintf(out, cap, "{\"seconds\":[");
			for (int i = 0; i < se->nhist; i++)
				k += (size_t)snprintf(out + k, cap - k, "%s%.4f", i ? "," : "", se->hist_t[i]);
			k += (size_t)snprintf(out + k, cap - k, "],\"relmse\":[");
			for (int i = 0; i < se->nhist; i++)
				k += (size_t)snprintf(out + k, cap - k, "%s%.6g", i ? "," : "", se->hist_e[i]);
			snprintf(out + k, cap - k, "]}");
			pthread_mutex_unlock(&se->mu);
			rd_http_respond_json(res, 200, out);
			rd_free(out);
		}
	} else if (!strcmp(rest, "histogram") && !strcmp(req->method, "GET")) {
		/* luminance of the mean image in cd/m^2 (scene light, before
		 * exposure), in half-stop bins from 2^-12 to 2^20; below and
		 * above count in the first and last bin, black apart */
		enum { NB = 64 };
		uint64_t bins[NB] = {0}, black = 0;
		char out[2048];
		lock_for_handler(se);
		const struct rd_accum *a = rd_renderer_accum(se->r);
		size_t n = (size_t)a->width * (size_t)a->height;
		for (size_t i = 0; i < n; i++) {
			double k = a->count[i] ? 1.0 / a->count[i] : 0;
			rd_vec3 c = rd_v3((float)(a->sum[3 * i] * k), (float)(a->sum[3 * i + 1] * k),
					  (float)(a->sum[3 * i + 2] * k));
			double y = rd_color_luminance(se->scene->space, c);
			if (!(y > 0)) {
				black++;
				continue;
			}
			int b = (int)floor((log2(y) + 12) * 2);
			bins[b < 0 ? 0 : b >= NB ? NB - 1 : b]++;
		}
		pthread_mutex_unlock(&se->mu);
		size_t k = (size_t)snprintf(out, sizeof(out), "{\"log2_nits_min\":-12,\"bin_stops\":0.5,"
					    "\"black\":%llu,\"counts\":[", (unsigned long long)black);
		for (int b = 0; b < NB; b++)
			k += (size_t)snprintf(out + k, sizeof(out) - k, "%s%llu", b ? "," : "",
					      (unsigned long long)bins[b]);
		snprintf(out + k, sizeof(out) - k, "]}");
		rd_http_respond_json(res, 200, out);
	} else if (!strcmp(rest, "probe") && !strcmp(req->method, "GET")) {
		probe(se, req, res);
	} else if (!strcmp(rest, "scene") && !strcmp(req->method, "GET")) {
		static const char *kinds[] = {"?", "rect", "triangle", "point", "spot", "sphere", "sun", "environment"};
		size_t cap = 4096 + 320 * (size_t)(se->scene->nlights < 256 ? se->scene->nlights : 256) +
			     100 * (size_t)(se->scene->nobjects < 256 ? se->scene->nobjects : 256) +
			     96 * (size_t)(se->scene->nmaterials < 256 ? se->scene->nmaterials : 256);
		char *out = rd_malloc(cap);
		struct rd_scene_features f;
		char feat[4096];
		if (!out) {
			rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
			session_put(s, se);
			return;
		}
		lock_for_handler(se);
		const struct rd_camera *c = &se->scene->camera;
		const double *off = se->scene->world_offset;
		rd_scene_features(se->scene, &f);
		rd_scene_features_json(&f, feat, sizeof(feat));
		/* a camera without an exposure has display scale 1: the EV100
		 * of 1 / (1.2 * 2^EV100) = 1 */
		double ev100 = c->has_ev100 ? (double)c->ev100 : log2(1 / 1.2);
		size_t k = (size_t)snprintf(
			out, cap,
			"{\"rendering_space\":\"%s\",\"cameras\":[{\"id\":\"camera\",\"origin\":[%.9g,%.9g,%.9g],"
			"\"target\":[%.9g,%.9g,%.9g],\"up\":[%g,%g,%g],\"vfov_deg\":%g,\"near_clip\":%.9g,"
			"\"ev100\":%.9g,"
			"\"exposure_given\":%s,\"exposure_scale\":%.9g}],\"world_offset\":[%.17g,%.17g,%.17g],"
			"\"lights\":[",
			rd_color_space_name(se->scene->space) ? rd_color_space_name(se->scene->space) : "rec709",
			c->origin.x + off[0], c->origin.y + off[1], c->origin.z + off[2],
			c->target.x + off[0], c->target.y + off[1], c->target.z + off[2], c->up.x,
			c->up.y, c->up.z, c->vfov_deg, c->near_clip, ev100, c->has_ev100 ? "true" : "false",
			rd_camera_exposure_scale(c), off[0], off[1], off[2]);
		/* the first 256 of each: ids are indices and names edits address */
		for (size_t i = 0; i < se->scene->nlights && i < 256 && k < cap; i++) {
			const struct rd_light *l = &se->scene->lights[i];
			unsigned kind = (unsigned)l->kind < 8 ? (unsigned)l->kind : 0;
			const char *unit;
			double in = light_intensity(se->scene->space, l, &unit);
			double yl = rd_color_luminance(se->scene->space, l->radiance);
			rd_vec3 lc = yl > 0 ? rd_v3_scale(l->radiance, (float)(1 / yl)) : l->radiance;
			/* what the light edit's shape fields set */
			char shape[160] = "";
			if (l->kind == RD_LIGHT_SPOT) {
				double o, b;
				rd_light_cone(l, &o, &b);
				snprintf(shape, sizeof(shape), ",\"direction\":[%.9g,%.9g,%.9g],"
					 "\"cone_angle_deg\":%.6g,\"blend\":%.6g", l->n.x, l->n.y, l->n.z, o, b);
			} else if (l->kind == RD_LIGHT_POINT && rd_v3_len(l->n) > 0) {
				/* a spot made a point keeps its direction */
				snprintf(shape, sizeof(shape), ",\"direction\":[%.9g,%.9g,%.9g]", l->n.x,
					 l->n.y, l->n.z);
			} else if (l->kind == RD_LIGHT_SPHERE) {
				snprintf(shape, sizeof(shape), ",\"radius\":%.9g", l->radius);
			} else if (l->kind == RD_LIGHT_SUN) {
				snprintf(shape, sizeof(shape), ",\"direction\":[%.9g,%.9g,%.9g],"
					 "\"angular_diameter_deg\":%.6g", l->n.x, l->n.y, l->n.z,
					 rd_light_sun_diameter(l));
			}
			k += (size_t)snprintf(out + k, cap - k,
					      "%s{\"index\":%zu,\"kind\":\"%s\",\"position\":[%.9g,%.9g,%.9g],"
					      "\"radiance\":[%g,%g,%g],\"intensity\":%g,\"unit\":\"%s\","
					      "\"color\":[%g,%g,%g],\"textured\":%s%s}", i ? "," : "", i,
					      kinds[kind], l->p.x + off[0], l->p.y + off[1], l->p.z + off[2], l->radiance.x, l->radiance.y,
					      l->radiance.z, in, unit, lc.x, lc.y, lc.z,
					      l->textured ? "true" : "false", shape);
		}
		k += (size_t)snprintf(out + k, cap > k ? cap - k : 0, "],\"materials\":[");
		for (size_t i = 0; i < se->scene->nmaterials && i < 256 && k < cap; i++) {
			const struct rd_material *m = &se->scene->materials[i];
			char name[64];
			snprintf(name, sizeof(name), "%s", m->name);
			for (char *q = name; *q; q++)
				if (*q == '"' || *q == '\\' || (unsigned char)*q < 0x20)
					*q = '?';
			k += (size_t)snprintf(out + k, cap - k, "%s{\"name\":\"%s\",\"albedo\":[%g,%g,%g],"
					      "\"emits\":%s}", i ? "," : "", name, m->albedo.x, m->albedo.y,
					      m->albedo.z, rd_v3_maxc(m->radiance) > 0 ? "true" : "false");
		}
		k += (size_t)snprintf(out + k, cap > k ? cap - k : 0, "],\"objects\":[");
		for (size_t i = 0; i < se->scene->nobjects && i < 256 && k < cap; i++) {
			char name[64];
			snprintf(name, sizeof(name), "%s", se->scene->objects[i].name);
			for (char *q = name; *q; q++)
				if (*q == '"' || *q == '\\' || (unsigned char)*q < 0x20)
					*q = '?';
			k += (size_t)snprintf(out + k, cap - k, "%s{\"id\":\"%s\",\"triangles\":%u}",
					      i ? "," : "", name, se->scene->objects[i].count);
		}
		if (k < cap)
			snprintf(out + k, cap - k, "],\"triangles\":%zu,\"features\":%s}",
				 se->scene->ntriangles, feat);
		pthread_mutex_unlock(&se->mu);
		rd_http_respond_json(res, 200, out);
		rd_free(out);
	} else {
		rd_http_respond_error(res, 404, "not_found", "no route %s %s", req->method, p);
	}
	session_put(s, se);
}

/* A request's "id" as JSON for an error's or an ack's "ref": a number,
 * or a string of at most 64 bytes (escaped by cJSON); "null" otherwise. */
static void ref_json(const cJSON *id, char *out, size_t cap)
{
	snprintf(out, cap, "null");
	if (!cJSON_IsNumber(id) && !(cJSON_IsString(id) && strlen(id->valuestring) <= 64))
		return;
	char *t = cJSON_PrintUnformatted(id);
	if (t && strlen(t) < cap)
		snprintf(out, cap, "%s", t);
	free(t);
}

/* Every request: the route's answer, and an error answer to a JSON body
 * with an "id" (an edit's, a create's) carries it as "ref", as the
 * stream's errors do. */
static void handle(void *ctx, const struct rd_http_request *req, struct rd_http_response *res)
{
	route(ctx, req, res);
	if (res->status < 400 || !req->body_len || !res->body || res->len < 2 ||
	    ((const char *)res->body)[res->len - 1] != '}' ||
	    strncmp(res->content_type, "application/json", 16) != 0)
		return;
	cJSON *j = cJSON_ParseWithLength(req->body, req->body_len);
	const cJSON *id = cJSON_IsObject(j) ? cJSON_GetObjectItemCaseSensitive(j, "id") : NULL;
	char ref[160];
	ref_json(id, ref, sizeof(ref));
	cJSON_Delete(j);
	if (!strcmp(ref, "null"))
		return;
	size_t n = res->len - 1 + strlen(ref) + 9;
	char *b = rd_malloc(n + 1);
	if (!b)
		return; /* the answer without its ref */
	memcpy(b, res->body, res->len - 1);
	snprintf(b + res->len - 1, n + 1 - (res->len - 1), ",\"ref\":%s}", ref);
	rd_free(res->body);
	res->body = b;
	res->len = strlen(b);
}

/* --- WebSocket streams --- */

struct stream_user {
	struct rd_service *s;
	struct session *se;
	enum rd_display display;
	enum rd_frame_format fmt;
	struct rd_framepack_params fp;
	double fps;
};

static int ws_open(void *ctx, const struct rd_http_request *req, struct rd_http_response *res,
		   void **conn_user)
{
	struct rd_service *s = ctx;
	char id[64] = "", rest[64] = "";
	if (sscanf(req->path, "/api/v1/sessions/%63[^/]/%63s", id, rest) != 2 ||
	    strcmp(rest, "stream") != 0) {
		rd_http_respond_error(res, 404, "not_found", "no stream at %s", req->path);
		return -1;
	}
	struct session *se = session_get(s, id, req->token, res);
	if (!se)
		return -1;
	lock_for_handler(se);
	int full = se->nsubs >= s->cfg.max_subscribers;
	pthread_mutex_unlock(&se->mu);
	if (full) {
		session_put(s, se);
		rd_http_respond_error(res, 503, "too_many_subscribers", "%d subscribers at most a session",
				      s->cfg.max_subscribers);
		return -1;
	}
	struct stream_user *u = rd_calloc(1, sizeof(*u));
	if (!u) {
		session_put(s, se);
		rd_http_respond_error(res, 503, "out_of_memory", "out of memory");
		return -1;
	}
	u->s = s;
	u->se = se;
	u->display = RD_DISPLAY_SDR_SRGB;
	u->fmt = RD_FRAME_RGBA8;
	u->fps = 30;
	rd_framepack_params_default(&u->fp);
	const char *d = rd_http_arg(req, "display"), *f = rd_http_arg(req, "format");
	const char *fps = rd_http_arg(req, "fps");
	if ((d && rd_display_parse(d, &u->display) != 0) ||
	    (f && rd_frame_format_parse(f, &u->fmt) != 0) ||
	    (fps && !(atof(fps) > 0 && atof(fps) <= 240))) {
		rd_free(u);
		session_put(s, se);
		rd_http_respond_error(res, 400, "bad_request", "display, format (rgba8, rgb10a2, "
				      "rgba16f) or fps (0..240) not understood");
		return -1;
	}
	/* the payload: zstd (default), delta-zstd (PNG-style filter + byte
	 * planes, lossless, 13-41 % smaller), jpeg (lossy, SDR RGBA8 only,
	 * 8-16x smaller: the low-bandwidth path) with quality 1..100 */
	const char *enc = rd_http_arg(req, "encoding"), *qual = rd_http_arg(req, "quality");
	if (enc) {
		if (!strcmp(enc, "zstd"))
			u->fp.encoding = RD_FRAMEPACK_ZSTD;
		else if (!strcmp(enc, "delta-zstd"))
			u->fp.encoding = RD_FRAMEPACK_DELTA_ZSTD;
		else if (!strcmp(enc, "jpeg"))
			u->fp.encoding = RD_FRAMEPACK_JPEG;
		else
			u->fp.encoding = 0;
	}
	if (qual)
		u->fp.quality = atoi(qual);
	if (!u->fp.encoding || !(u->fp.quality >= 1 && u->fp.quality <= 100) ||
	    (u->fp.encoding == RD_FRAMEPACK_JPEG &&
	     (rd_display_is_ssts(u->display) || (f && u->fmt != RD_FRAME_RGBA8)))) {
		rd_free(u);
		session_put(s, se);
		rd_http_respond_error(res, 400, "bad_request", "encoding zstd, delta-zstd or jpeg "
				      "(jpeg: SDR displays, rgba8), quality 1..100");
		return -1;
	}
	if (fps)
		u->fps = atof(fps);
	if (u->display == RD_DISPLAY_SCRGB)
		u->fmt = RD_FRAME_RGBA16F;
	else if (rd_display_is_ssts(u->display) && u->fmt == RD_FRAME_RGBA8)
		u->fmt = RD_FRAME_RGB10A2;
	*conn_user = u;
	return 0;
}

static void on_text(void *user, struct rd_ws_conn *c, const char *text, size_t len)
{
	struct stream_user *u = user;
	cJSON *j = cJSON_ParseWithLength(text, len);
	const cJSON *ref = cJSON_IsObject(j) ? cJSON_GetObjectItemCaseSensitive(j, "id") : NULL;
	char refs[160], out[512]; /* out: room for the longest message and refs */
	ref_json(ref, refs, sizeof(refs)); /* escaped: an id may hold quotes */
	if (!cJSON_IsObject(j)) {
		snprintf(out, sizeof(out), "{\"type\":\"error\",\"code\":\"bad_json\",\"message\":"
			 "\"messages are JSON objects\",\"ref\":%s}", refs);
		rd_ws_conn_send_text(c, out);
	} else if (cJSON_IsString(cJSON_GetObjectItemCaseSensitive(j, "type")) &&
		   !strcmp(cJSON_GetObjectItemCaseSensitive(j, "type")->valuestring, "object")) {
		/* a BVH build would hold the I/O thread: geometry goes by REST */
		snprintf(out, sizeof(out), "{\"type\":\"error\",\"code\":\"bad_edit\",\"message\":"
			 "\"object edits go through POST /api/v1/sessions/{id}/edits\",\"ref\":%s}", refs);
		rd_ws_conn_send_text(c, out);
	} else if (check_edit(u->s, u->se, text, out, sizeof(out)) != 0) {
		char msg[640];
		for (char *p = out; *p; p++) /* the reason may quote the edit */
			if (*p == '"' || *p == '\\')
				*p = '\'';
			else if ((unsigned char)*p < 0x20)
				*p = ' ';
		snprintf(msg, sizeof(msg), "{\"type\":\"error\",\"code\":\"bad_edit\",\"message\":"
			 "\"%.200s\",\"ref\":%s}", out + (strncmp(out, "bad_edit: ", 10) ? 0 : 10), refs);
		rd_ws_conn_send_text(c, msg);
	} else {
		/* edits are queued for the scheduler: the I/O thread waits only
		 * for the short check above */
		uint64_t seq = queue_edit(u->se, text);
		if (seq)
			snprintf(out, sizeof(out), "{\"type\":\"ack\",\"edit_seq\":%llu,\"ref\":%s}",
				 (unsigned long long)seq, refs);
		else
			snprintf(out, sizeof(out), "{\"type\":\"error\",\"code\":\"too_many_edits\","
				 "\"message\":\"the edit queue is full\",\"ref\":%s}", refs);
		rd_ws_conn_send_text(c, out);
	}
	cJSON_Delete(j);
}

static void on_closed(void *user, struct rd_ws_conn *c)
{
	struct stream_user *u = user;
	(void)c;
	session_put(u->s, u->se);
	rd_free(u);
}

static void ws_ready(void *ctx, void *conn_user, struct rd_ws_conn *c)
{
	struct rd_service *s = ctx;
	struct stream_user *u = conn_user;
	struct session *se = u->se;
	struct rd_framepack_enc *enc = NULL;
	struct rd_error err;
	(void)s;
	lock_for_handler(se);
	unsigned char *pix = rd_malloc((size_t)se->set.width * (size_t)se->set.height * 8);
	if (!pix || se->nsubs >= s->cfg.max_subscribers || rd_framepack_enc_create(&enc, &err)) {
		pthread_mutex_unlock(&se->mu);
		rd_free(pix);
		rd_ws_conn_close(c, 1013, "no room for another subscriber");
	} else {
		struct sub *sb = &se->subs[se->nsubs++];
		memset(sb, 0, sizeof(*sb));
		rd_ws_conn_retain(c);
		sb->conn = c;
		sb->display = u->display;
		sb->fmt = u->fmt;
		sb->fp = u->fp;
		sb->enc = enc;
		sb->pix = pix;
		sb->interval = 1.0 / u->fps;
		pthread_mutex_unlock(&se->mu);
	}
	struct rd_ws_conn_handlers h = {u, on_text, on_closed};
	rd_ws_conn_set_handlers(c, &h);
}

void rd_service_http_handlers(struct rd_service *s, struct rd_http_handlers *out)
{
	out->ctx = s;
	out->handle = handle;
	out->ws_open = ws_open;
	out->ws_ready = ws_ready;
}

enum rd_status rd_service_create(struct rd_service **out, const struct rd_service_config *cfg,
				 struct rd_error *err)
{
	struct rd_service *s = rd_calloc(1, sizeof(*s));
	enum rd_status st;
	*out = NULL;
	if (!s)
		return rd_error_set(err, RD_ERR_NOMEM, "out of memory");
	s->cfg = *cfg;
	if (s->cfg.max_sessions <= 0 || s->cfg.max_sessions > MAX_SESSIONS)
		s->cfg.max_sessions = cfg->max_sessions > MAX_SESSIONS ? MAX_SESSIONS : 8;
	if (s->cfg.max_subscribers <= 0 || s->cfg.max_subscribers > MAX_SUBS)
		s->cfg.max_subscribers = 8;
	if (s->cfg.max_triangles <= 0)
		s->cfg.max_triangles = 50000000;
	if (s->cfg.max_pixels <= 0)
		s->cfg.max_pixels = 3840 * 2160;
	if (cfg->web_root && !realpath(cfg->web_root, s->web_root))
		s->web_root[0] = '\0'; /* no viewer: / answers the placeholder page */
	if (cfg->scene_root && !realpath(cfg->scene_root, s->scene_root)) {
		rd_free(s);
		return rd_error_set(err, RD_ERR_USAGE, "--scene-root %s: not a directory", cfg->scene_root);
	}
	pthread_mutex_init(&s->mu, NULL);
	if ((st = rd_rtdevice_create(&s->dev, cfg->threads, err)) ||
	    (st = rd_pool_create(&s->pool, cfg->threads, err))) {
		rd_service_destroy(s);
		return st;
	}
	if (pthread_create(&s->sched, NULL, sched_main, s) != 0) {
		rd_service_destroy(s);
		return rd_error_set(err, RD_ERR_RUNTIME, "cannot start the scheduler");
	}
	s->stop = 0;
	*out = s;
	return RD_OK;
}

void rd_service_destroy(struct rd_service *s)
{
	if (!s)
		return;
	pthread_mutex_lock(&s->mu);
	int running = s->pool != NULL;
	s->stop = 1;
	pthread_mutex_unlock(&s->mu);
	if (running && s->sched)
		pthread_join(s->sched, NULL);
	for (int i = 0; i < s->n; i++)
		session_put(s, s->sessions[i]);
	rd_pool_destroy(s->pool);
	rd_rtdevice_destroy(s->dev);
	pthread_mutex_destroy(&s->mu);
	rd_free(s);
}
