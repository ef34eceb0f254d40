// Generates tests/data/aces_ocio_ref.txt: ACES output-transform references
// from OpenColorIO's built-in transforms, an implementation independent of
// rayd's, for tests/unit/color/test_aces.c. Run once and commit the output:
//
//   apt-get install libopencolorio-dev      (Debian bookworm: OCIO 2.1.2)
//   g++ -O2 -std=c++17 tests/tools/aces_ocio_ref.cpp -lOpenColorIO -o /tmp/ref
//   /tmp/ref > tests/data/aces_ocio_ref.txt
//
// OCIO's ACES builtins end in CIE XYZ D65 without a gamut clamp (SDR: 1.0 =
// display white; HDR: cd/m^2 / 100), so the last step is done here in
// double, as the CTL does it: XYZ -> display RGB (a matrix from the display
// primaries, computed below), clamp (SDR 0..1, PQ >= 0, scRGB none), and
// the display curve (moncurve_r 2.4/0.055, BT.1886 gamma 2.4, ST 2084).
// The input side uses OCIO too: ACEScg_to_ACES2065-1, the inverse of
// ACES-AP1_to_LINEAR-REC709_BFD, and the blue-light LMT (blended here).
//
// The last column flags rows where OCIO and the CTL part ways on purpose:
// "halfmax" when an AP1 value of the RRT may pass HALF_MAX (65504), which
// the CTL clamps (rrt_sweeteners) and OCIO 2.1 does not; the C test skips
// those rows here and checks them against tests/data/aces_ctl_ref.txt.
#include <OpenColorIO/OpenColorIO.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace OCIO = OCIO_NAMESPACE;

namespace {

struct Prim {
	double rx, ry, gx, gy, bx, by, wx, wy;
};

const Prim kRec709 = {0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290};
const Prim kRec2020 = {0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290};
const Prim kP3D65 = {0.680, 0.320, 0.265, 0.690, 0.150, 0.060, 0.3127, 0.3290};

using M3 = double[3][3];

void invert(const M3 a, M3 out)
{
	double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
		     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
		     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			// cofactor of a[j][i]
			int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
			out[i][j] = (a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]) / det;
		}
}

// XYZ -> RGB for primaries p (RP 177 normalised primary matrix, inverted).
void xyz_to_rgb(const Prim &p, M3 out)
{
	M3 prim = {{p.rx, p.gx, p.bx}, {p.ry, p.gy, p.by},
		   {1 - p.rx - p.ry, 1 - p.gx - p.gy, 1 - p.bx - p.by}};
	M3 inv, npm;
	invert(prim, inv);
	double w[3] = {p.wx / p.wy, 1.0, (1 - p.wx - p.wy) / p.wy};
	for (int i = 0; i < 3; i++) {
		double s = inv[i][0] * w[0] + inv[i][1] * w[1] + inv[i][2] * w[2];
		for (int k = 0; k < 3; k++)
			npm[k][i] = prim[k][i] * s;
	}
	invert(npm, out);
}

double pq(double nits)
{
	const double m1 = 2610.0 / 4096.0 / 4.0, m2 = 2523.0 / 4096.0 * 128.0;
	const double c1 = 3424.0 / 4096.0, c2 = 2413.0 / 4096.0 * 32.0, c3 = 2392.0 / 4096.0 * 32.0;
	double y = std::pow(std::max(nits, 0.0) / 10000.0, m1);
	return std::pow((c1 + c2 * y) / (1.0 + c3 * y), m2);
}

double moncurve_r(double y)
{
	const double g = 2.4, o = 0.055;
	const double yb = std::pow(o * g / ((g - 1.0) * (1.0 + o)), g);
	const double rs = std::pow((g - 1.0) / o, g - 1.0) * std::pow((1.0 + o) / g, g);
	return y >= yb ? (1.0 + o) * std::pow(y, 1.0 / g) - o : y * rs;
}

struct Display {
	const char *name, *style;
	const Prim *prim;
	enum { SRGB, BT1886, PQ, SCRGB } curve;
	double nits; // XYZ scale: 1 for SDR, 100 for the HDR builtins (nits/100)
};

const Display kDisplays[] = {
	{"sdr-srgb", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - SDR-VIDEO_1.0", &kRec709,
	 Display::SRGB, 1},
	{"sdr-rec709", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - SDR-VIDEO_1.0", &kRec709,
	 Display::BT1886, 1},
	{"hdr10-1000", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - HDR-VIDEO-1000nit-15nit-REC2020lim_1.1",
	 &kRec2020, Display::PQ, 100},
	{"hdr10-2000", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - HDR-VIDEO-2000nit-15nit-REC2020lim_1.1",
	 &kRec2020, Display::PQ, 100},
	{"hdr10-4000", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - HDR-VIDEO-4000nit-15nit-REC2020lim_1.1",
	 &kRec2020, Display::PQ, 100},
	{"p3d65-pq-1000", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - HDR-VIDEO-1000nit-15nit-P3lim_1.1",
	 &kP3D65, Display::PQ, 100},
	{"scrgb", "ACES-OUTPUT - ACES2065-1_to_CIE-XYZ-D65 - HDR-VIDEO-1000nit-15nit-REC2020lim_1.1",
	 &kRec709, Display::SCRGB, 100},
};

OCIO::ConstCPUProcessorRcPtr builtin(OCIO::ConstConfigRcPtr cfg, const char *style,
				     OCIO::TransformDirection dir = OCIO::TRANSFORM_DIR_FORWARD)
{
	auto t = OCIO::BuiltinTransform::Create();
	t->setStyle(style);
	t->setDirection(dir);
	return cfg->getProcessor(t)->getOptimizedCPUProcessor(OCIO::OPTIMIZATION_NONE);
}

// splitmix64: a fixed, portable sequence
uint64_t g_state = 0x5eed2024ACE5ULL;
double uniform()
{
	uint64_t z = (g_state += 0x9e3779b97f4a7c15ULL);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
	z ^= z >> 31;
	return (double)(z >> 11) / 9007199254740992.0;
}
double range(double lo, double hi) { return lo + (hi - lo) * uniform(); }

struct Rgb {
	float v[3];
};

std::vector<Rgb> colours()
{
	std::vector<Rgb> c = {
		{{0, 0, 0}},	      {{0.001f, 0.001f, 0.001f}}, {{0.18f, 0.18f, 0.18f}},
		{{1, 1, 1}},	      {{16, 16, 16}},		  {{1e5f, 1e5f, 1e5f}},
		{{1, 0, 0}},	      {{0, 1, 0}},		  {{0, 0, 1}},
		{{-0.1f, 0.5f, 0.2f}}, {{0.5f, 0.4f, 0.3f}},	  {{1e5f, 0, 0}},
	};
	auto add = [&](double r, double g, double b) { c.push_back({{(float)r, (float)g, (float)b}}); };
	for (int i = 0; i < 46; i++) // plain colours
		add(uniform(), uniform(), uniform());
	for (int i = 0; i < 50; i++) { // any brightness, 1e-6 .. 1e5
		double l = std::pow(10.0, range(-6, 5));
		add(l * uniform(), l * uniform(), l * uniform());
	}
	for (int i = 0; i < 40; i++) { // negatives
		double l = std::pow(10.0, range(-3, 3));
		add(l * range(-0.5, 1.5), l * range(-0.5, 1.5), l * range(-0.5, 1.5));
	}
	for (int i = 0; i < 32; i++) { // saturated and out of gamut
		double l = std::pow(10.0, range(-2, 5)), v[3];
		int k = i % 3;
		for (int j = 0; j < 3; j++)
			v[j] = j == k ? l : l * range(-0.3, 0.1);
		add(v[0], v[1], v[2]);
	}
	for (int i = 0; i < 20; i++) { // very bright
		double l = std::pow(10.0, range(4, 5));
		add(l * range(0.2, 1), l * range(0.2, 1), l * range(0.2, 1));
	}
	return c;
}

} // namespace

int main()
{
	auto cfg = OCIO::Config::CreateRaw();
	auto acescg = builtin(cfg, "ACEScg_to_ACES2065-1");
	auto rec709_to_ap1 = builtin(cfg, "UTILITY - ACES-AP1_to_LINEAR-REC709_BFD",
				     OCIO::TRANSFORM_DIR_INVERSE);
	auto lmt = builtin(cfg, "ACES-LMT - BLUE_LIGHT_ARTIFACT_FIX");
	auto ap0_to_ap1 = builtin(cfg, "ACEScg_to_ACES2065-1", OCIO::TRANSFORM_DIR_INVERSE);
	std::vector<Rgb> cs = colours();

	std::printf("# ACES output transforms by OpenColorIO %s built-ins; made by "
		    "tests/tools/aces_ocio_ref.cpp (see there).\n",
		    OCIO::GetVersion());
	std::printf("# space display blue_fix r g b -> out_r out_g out_b (display signal; "
		    "scrgb linear, 1.0 = 80 cd/m^2) flag\n");

	auto emit = [&](const char *space, const Display &d, double fix, const Rgb &in) {
		float p[3] = {in.v[0], in.v[1], in.v[2]};
		if (std::string(space) == "rec709")
			rec709_to_ap1->applyRGB(p);
		if (std::string(space) != "ap0")
			acescg->applyRGB(p);
		if (fix > 0) {
			float q[3] = {p[0], p[1], p[2]};
			lmt->applyRGB(q);
			for (int k = 0; k < 3; k++)
				p[k] = (float)((1 - fix) * p[k] + fix * q[k]);
		}
		// AP1 of the clamped AP0, with room for the glow (at most 1.05)
		float q[3] = {std::max(p[0], 0.f), std::max(p[1], 0.f), std::max(p[2], 0.f)};
		ap0_to_ap1->applyRGB(q);
		bool halfmax = std::max(q[0], std::max(q[1], q[2])) > 45000.f;
		builtin(cfg, d.style)->applyRGB(p);
		M3 m;
		xyz_to_rgb(*d.prim, m);
		double out[3];
		for (int i = 0; i < 3; i++) {
			double v = (m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2]) * d.nits;
			switch (d.curve) {
			case Display::SRGB: v = moncurve_r(std::min(std::max(v, 0.0), 1.0)); break;
			case Display::BT1886: v = std::pow(std::min(std::max(v, 0.0), 1.0), 1 / 2.4); break;
			case Display::PQ: v = pq(std::max(v, 0.0)); break;
			case Display::SCRGB: v = v / 80.0; break;
			}
			out[i] = v;
		}
		std::printf("%s %s %g %.9g %.9g %.9g %.10g %.10g %.10g %s\n", space, d.name, fix, in.v[0],
			    in.v[1], in.v[2], out[0], out[1], out[2], halfmax ? "halfmax" : "ok");
	};

	for (const Display &d : kDisplays)
		for (const Rgb &c : cs)
			emit("ap0", d, 0, c);
	// The LMT blend and the other input spaces on a subset
	for (size_t i = 0; i < cs.size(); i += 5) {
		for (double fix : {0.5, 1.0}) {
			emit("ap0", kDisplays[0], fix, cs[i]);
			emit("ap0", kDisplays[2], fix, cs[i]);
		}
		for (const char *space : {"acescg", "rec709"}) {
			emit(space, kDisplays[0], 0, cs[i]);
			emit(space, kDisplays[1], 0, cs[i]);
			emit(space, kDisplays[2], 0, cs[i]);
		}
	}
	return 0;
}
