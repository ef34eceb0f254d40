/* A spectral reference path tracer: hero-wavelength sampling (Wilkie et
 * al. 2014) over 360-830 nm, RGB albedos and light colours uplifted to
 * spectra (Jakob & Hanika 2019), the CIE 1931 2-degree observer; the image
 * comes out as linear RGB in the scene's rendering space, so it goes
 * through the same display transforms as the RGB integrator's.
 * render/ — a reference: correct first, then multithreaded on the pool. */
#ifndef RD_RENDER_SPECTRAL_H
#define RD_RENDER_SPECTRAL_H

#include <stdint.h>

#include "core/err.h"
#include "core/pool.h"
#include "render/accum.h"
#include "scene/accel.h"
#include "scene/scene.h"

/* The wavelength range paths sample, nm. */
#define RD_SPECTRAL_LAMBDA_MIN 360.0
#define RD_SPECTRAL_LAMBDA_MAX 830.0
/* Wavelengths a path carries: one hero and three rotated by a quarter of
 * the range each. */
#define RD_SPECTRAL_NLAMBDA 4

/* --- colorimetry (pure functions, any thread) ---
 *
 * XYZ here is always "D65-referred": relative to the CIE D65 white with
 * Y = 1, after a Bradford step that maps the white the observer fit gives
 * for the D65 spectrum exactly onto the nominal D65 chromaticity
 * (x 0.3127, y 0.3290), so a D65 spectrum is exactly XYZ of RGB (1,1,1)
 * in every D65 space. Colours of other whites (ACEScg) are adapted to D65
 * with Bradford first, as core/colorspace.h converts between spaces. */

/* The CIE 1931 2-degree colour-matching functions at lambda (nm), the
 * multi-lobe fit of Wyman, Sloan & Shirley 2013. */
void rd_spectral_cmf(double lambda, double xyz[3]);
/* The CIE D65 relative spectral power (100 at 560 nm) at lambda, linear
 * between the CIE 5 nm table values; 0 outside 360-830 nm. */
double rd_spectral_d65(double lambda);

/* The D65-referred XYZ of a spectrum sampled at 1 nm from 360 to 830 nm
 * (471 values) seen as an emitter; D65 itself gives the D65 white, Y = 1. */
void rd_spectral_emission_xyz(const double spd[471], double xyz[3]);

/* The sigmoid-polynomial reflectance of Jakob & Hanika 2019 at lambda:
 * S(c0 t^2 + c1 t + c2), t = (lambda - 360) / 470, S(x) = 1/2 + x /
 * (2 sqrt(1 + x^2)); always in [0, 1]. */
double rd_spectral_reflectance(const double coef[3], double lambda);

/* Fits coef so that the reflectance, lit by D65, has the D65-referred XYZ
 * xyz (Y of a perfect white = 1), by damped Gauss-Newton steps in CIELAB
 * walked out from a grey of the same Y. Returns the CIEDE2000 difference
 * left (0 for a colour the model reproduces; large for one outside the
 * set of reflectances, e.g. Y > 1 or beyond the spectral locus). */
double rd_spectral_fit(const double xyz[3], double coef[3]);

/* CIELAB (CIE 15:2004) of a D65-referred XYZ, white D65 with Yn = 1. */
void rd_spectral_xyz_to_lab(const double xyz[3], double lab[3]);
/* CIEDE2000 (Sharma, Wu & Dalal 2005) between two CIELAB colours. */
double rd_spectral_ciede2000(const double lab1[3], const double lab2[3]);

/* The matrix from linear RGB in rendering space s to D65-referred XYZ:
 * s's normalised primary matrix, then Bradford from s's white to D65
 * (core/colorspace.h), in double. */
void rd_spectral_space_to_xyz(enum rd_color_space s, double m[3][3]);

/* --- the renderer --- */

struct rd_spectral_settings {
	int width, height;
	int max_bounces; /* as rd_render_settings: -1 unbounded */
	int rr_depth;    /* Russian roulette from this many reflections; < 0: off */
	uint32_t seed;
};

/* 512 x 512, 8 bounces, RR from 3, seed 1 (the RGB integrator's defaults). */
void rd_spectral_settings_default(struct rd_spectral_settings *s);

struct rd_spectral;

/* Creates a spectral renderer for scene + accel (the scene is borrowed and
 * must outlive it; the accel is retained). Every material and light
 * colour is uplifted here (a fit per distinct colour). Refuses, with
 * RD_ERR_INPUT and the reason in err, scenes it cannot render spectrally:
 * textured materials and environment maps. RD_ERR_USAGE for a bad
 * resolution or bounce count, RD_ERR_NOMEM. */
enum rd_status rd_spectral_create(struct rd_spectral **out, const struct rd_scene *scene,
				  struct rd_accel *accel, const struct rd_spectral_settings *s,
				  struct rd_error *err);

/* Adds spp samples to every pixel, on pool (tiles of 16 x 16 pixels; the
 * image does not depend on the thread count). Blocks until done; not
 * reentrant on one renderer. Samples are deposited as linear RGB of the
 * scene's rendering space; NaN/Inf samples are dropped and counted. */
void rd_spectral_render(struct rd_spectral *sp, struct rd_pool *pool, int spp);

/* The accumulation (mean, variance: render/accum.h); samples per pixel
 * so far; samples dropped as NaN/Inf; the number of colours whose uplift
 * left more than 1 CIEDE2000 (they render with the nearest spectrum the
 * model has), and in *worst_de (may be NULL) the largest residual of all
 * the scene's fits (for an emitter: of its chromaticity). */
const struct rd_accum *rd_spectral_accum(const struct rd_spectral *sp);
uint64_t rd_spectral_spp(const struct rd_spectral *sp);
uint64_t rd_spectral_dropped(const struct rd_spectral *sp);
int rd_spectral_poor_fits(const struct rd_spectral *sp, double *worst_de);

/* Clears the accumulation (the uplift is kept). */
void rd_spectral_reset(struct rd_spectral *sp);

/* NULL is a no-op. */
void rd_spectral_destroy(struct rd_spectral *sp);

#endif
