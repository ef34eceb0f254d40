#!/usr/bin/env python3
"""Generates tests/data/aces_ctl_ref.txt: ACES output-transform references
from a line-by-line restatement of the aces-dev CTL (transforms/ctl, v1.5
tags: RRT a1.0.3, ODT.Academy.{RGBmonitor,Rec709}_100nits_dim a1.0.3,
ACESlib.OutputTransforms/SSTS a1.1.0, LMT.Academy.BlueLightArtifactFix
a1.1.0) in Python doubles, kept in the CTL's own shape: row vectors and
4x4 matrices (mult_f3_f44), matrices built from chromaticities at every
use, the AP1 -> AP0 -> AP1 round trip between the RRT and the ODT, and no
folding, so that it checks rayd's folded, shortcut C code
(server/color/aces.c) rather than repeating it.

    python3 tests/tools/aces_ctl_ref.py > tests/data/aces_ctl_ref.txt

It takes its colours from tests/data/aces_ocio_ref.txt (the OCIO rows) and
adds rows of its own: Rec.2020 input, other Y_MIN/Y_MID/Y_MAX, the LMT at
other strengths, and the remap to other panels (decode, Bradford matrix
with calculate_rgb_to_rgb_matrix, clamp, encode). scRGB is rayd's own
definition: the hdr10-1000 RRTODT's XYZ after limit_to_primaries and the
CAT, times Y_MAX (stretch black), as Rec.709 / 80, unclamped.
"""
import math
import os
import sys

HALF_MIN = 5.96046448e-08
HALF_MAX = 65504.0
HALF_POS_INF = float("inf")

# --- ACESlib.Utilities ---


def ctl_max(a, b):
    return a if a > b else b


def ctl_min(a, b):
    return a if a < b else b


def clamp(v, lo, hi):
    return ctl_max(lo, ctl_min(v, hi))


def clamp_f3(v, lo, hi):
    return [clamp(x, lo, hi) for x in v]


def sign(x):
    return -1 if x < 0 else (1 if x > 0 else 0)


def log2(x):
    return math.log(x) / math.log(2.0)


def pow10(x):
    return 10.0 ** x


def mult_f3_f33(v, m):  # row vector times 3x3
    return [v[0] * m[0][j] + v[1] * m[1][j] + v[2] * m[2][j] for j in range(3)]


def mult_f3_f44(v, m):  # row vector (w = 1) times 4x4, then divided by w
    o = [v[0] * m[0][j] + v[1] * m[1][j] + v[2] * m[2][j] + m[3][j] for j in range(4)]
    return [o[0] / o[3], o[1] / o[3], o[2] / o[3]]


def mult_f33_f33(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mult_f44_f44(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def invert(m):
    n = len(m)
    a = [list(map(float, row)) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(m)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(a[r][c]))
        a[c], a[p] = a[p], a[c]
        piv = a[c][c]
        a[c] = [x / piv for x in a[c]]
        for r in range(n):
            if r != c:
                f = a[r][c]
                a[r] = [x - f * y for x, y in zip(a[r], a[c])]
    return [row[n:] for row in a]


def transpose(m):
    return [list(r) for r in zip(*m)]


def interpolate1D(table, p):
    if p <= table[0][0]:
        return table[0][1]
    if p >= table[-1][0]:
        return table[-1][1]
    for i in range(len(table) - 1):
        if table[i][0] <= p < table[i + 1][0]:
            s = (p - table[i][0]) / (table[i + 1][0] - table[i][0])
            return table[i][1] * (1 - s) + table[i + 1][1] * s
    return table[-1][1]


# --- ACESlib.Utilities_Color ---

AP0 = ((0.73470, 0.26530), (0.00000, 1.00000), (0.00010, -0.07700), (0.32168, 0.33767))
AP1 = ((0.713, 0.293), (0.165, 0.830), (0.128, 0.044), (0.32168, 0.33767))
REC709_PRI = ((0.64, 0.33), (0.30, 0.60), (0.15, 0.06), (0.3127, 0.3290))
REC2020_PRI = ((0.708, 0.292), (0.170, 0.797), (0.131, 0.046), (0.3127, 0.3290))
P3D65_PRI = ((0.680, 0.320), (0.265, 0.690), (0.150, 0.060), (0.3127, 0.3290))


def RGBtoXYZ(c, Y):
    """CTL built-in (OpenEXR ImfChromaticities RGBtoXYZ): row-vector 4x4."""
    (rx, ry), (gx, gy), (bx, by), (wx, wy) = c
    X = wx * Y / wy
    Z = (1 - wx - wy) * Y / wy
    d = rx * (by - gy) + bx * (gy - ry) + gx * (ry - by)
    Sr = (X * (by - gy) - gx * (Y * (by - 1) + by * (X + Z)) + bx * (Y * (gy - 1) + gy * (X + Z))) / d
    Sg = (X * (ry - by) + rx * (Y * (by - 1) + by * (X + Z)) - bx * (Y * (ry - 1) + ry * (X + Z))) / d
    Sb = (X * (gy - ry) - rx * (Y * (gy - 1) + gy * (X + Z)) + gx * (Y * (ry - 1) + ry * (X + Z))) / d
    return [[Sr * rx, Sr * ry, Sr * (1 - rx - ry), 0.0],
            [Sg * gx, Sg * gy, Sg * (1 - gx - gy), 0.0],
            [Sb * bx, Sb * by, Sb * (1 - bx - by), 0.0],
            [0.0, 0.0, 0.0, 1.0]]


def XYZtoRGB(c, Y):
    return invert(RGBtoXYZ(c, Y))


def XYZ_2_xyY(XYZ):
    divisor = XYZ[0] + XYZ[1] + XYZ[2]
    if divisor == 0.0:
        divisor = 1e-10
    return [XYZ[0] / divisor, XYZ[1] / divisor, XYZ[1]]


def xyY_2_XYZ(xyY):
    return [xyY[0] * xyY[2] / ctl_max(xyY[1], 1e-10), xyY[2],
            (1.0 - xyY[0] - xyY[1]) * xyY[2] / ctl_max(xyY[1], 1e-10)]


def rgb_2_hue(rgb):
    if rgb[0] == rgb[1] and rgb[1] == rgb[2]:
        hue = float("nan")
    else:
        hue = (180.0 / math.pi) * math.atan2(math.sqrt(3) * (rgb[1] - rgb[2]), 2 * rgb[0] - rgb[1] - rgb[2])
    if hue < 0.0:
        hue = hue + 360.0
    return hue


def rgb_2_yc(rgb, ycRadiusWeight=1.75):
    r, g, b = rgb
    c2 = b * (b - g) + g * (g - r) + r * (r - b)
    if c2 < 0:  # the CTL's sqrt would give NaN; rayd takes 0 (see aces.c)
        print("warning: negative chroma term %r for %r" % (c2, rgb), file=sys.stderr)
        c2 = 0.0
    return (b + g + r + ycRadiusWeight * math.sqrt(c2)) / 3.0


CONE_RESP_MAT_BRADFORD = [[0.89510, -0.75020, 0.03890],
                          [0.26640, 1.71350, -0.06850],
                          [-0.16140, 0.03670, 1.02960]]


def calculate_cat_matrix(src_xy, des_xy, coneRespMat=CONE_RESP_MAT_BRADFORD):
    src_XYZ = xyY_2_XYZ([src_xy[0], src_xy[1], 1.0])
    des_XYZ = xyY_2_XYZ([des_xy[0], des_xy[1], 1.0])
    s = mult_f3_f33(src_XYZ, coneRespMat)
    d = mult_f3_f33(des_XYZ, coneRespMat)
    vk = [[d[0] / s[0], 0, 0], [0, d[1] / s[1], 0], [0, 0, d[2] / s[2]]]
    return mult_f33_f33(coneRespMat, mult_f33_f33(vk, invert(coneRespMat)))


def calculate_rgb_to_rgb_matrix(src, dst):
    a = [r[:3] for r in RGBtoXYZ(src, 1.0)[:3]]
    cat = calculate_cat_matrix(src[3], dst[3])
    b = [r[:3] for r in XYZtoRGB(dst, 1.0)[:3]]
    return mult_f33_f33(a, mult_f33_f33(cat, b))


def calc_sat_adjust_matrix(sat, rgb2Y):
    M = [[0.0] * 3 for _ in range(3)]
    M[0][0] = (1.0 - sat) * rgb2Y[0] + sat
    M[1][0] = (1.0 - sat) * rgb2Y[0]
    M[2][0] = (1.0 - sat) * rgb2Y[0]
    M[0][1] = (1.0 - sat) * rgb2Y[1]
    M[1][1] = (1.0 - sat) * rgb2Y[1] + sat
    M[2][1] = (1.0 - sat) * rgb2Y[1]
    M[0][2] = (1.0 - sat) * rgb2Y[2]
    M[1][2] = (1.0 - sat) * rgb2Y[2]
    M[2][2] = (1.0 - sat) * rgb2Y[2] + sat
    return transpose(M)


def moncurve_r(y, gamma, offs):
    yb = math.pow(offs * gamma / ((gamma - 1.0) * (1.0 + offs)), gamma)
    rs = math.pow((gamma - 1.0) / offs, gamma - 1.0) * math.pow((1.0 + offs) / gamma, gamma)
    return (1.0 + offs) * math.pow(y, 1.0 / gamma) - offs if y >= yb else y * rs


def moncurve_f(x, gamma, offs):
    fs = ((gamma - 1.0) / offs) * math.pow(offs * gamma / ((gamma - 1.0) * (1.0 + offs)), gamma)
    xb = offs / (gamma - 1.0)
    return math.pow((x + offs) / (1.0 + offs), gamma) if x >= xb else x * fs


def bt1886_r(L, gamma, Lw, Lb):
    a = math.pow(math.pow(Lw, 1.0 / gamma) - math.pow(Lb, 1.0 / gamma), gamma)
    b = math.pow(Lb, 1.0 / gamma) / (math.pow(Lw, 1.0 / gamma) - math.pow(Lb, 1.0 / gamma))
    return math.pow(ctl_max(L / a, 0.0), 1.0 / gamma) - b


def bt1886_f(V, gamma, Lw, Lb):
    a = math.pow(math.pow(Lw, 1.0 / gamma) - math.pow(Lb, 1.0 / gamma), gamma)
    b = math.pow(Lb, 1.0 / gamma) / (math.pow(Lw, 1.0 / gamma) - math.pow(Lb, 1.0 / gamma))
    return a * math.pow(ctl_max(V + b, 0.0), gamma)


pq_m1 = 0.1593017578125
pq_m2 = 78.84375
pq_c1 = 0.8359375
pq_c2 = 18.8515625
pq_c3 = 18.6875
pq_C = 10000.0


def Y_2_ST2084(C):
    L = C / pq_C
    Lm = math.pow(L, pq_m1)
    N = (pq_c1 + pq_c2 * Lm) / (1.0 + pq_c3 * Lm)
    return math.pow(N, pq_m2)


def ST2084_2_Y(N):
    Np = math.pow(N, 1.0 / pq_m2)
    L = Np - pq_c1
    if L < 0.0:
        L = 0.0
    L = L / (pq_c2 - pq_c3 * Np)
    return math.pow(L, 1.0 / pq_m1) * pq_C


# --- ACESlib.Transform_Common ---

AP0_2_XYZ_MAT = RGBtoXYZ(AP0, 1.0)
XYZ_2_AP0_MAT = XYZtoRGB(AP0, 1.0)
AP1_2_XYZ_MAT = RGBtoXYZ(AP1, 1.0)
XYZ_2_AP1_MAT = XYZtoRGB(AP1, 1.0)
AP0_2_AP1_MAT = mult_f44_f44(AP0_2_XYZ_MAT, XYZ_2_AP1_MAT)
AP1_2_AP0_MAT = mult_f44_f44(AP1_2_XYZ_MAT, XYZ_2_AP0_MAT)
AP1_RGB2Y = [AP1_2_XYZ_MAT[0][1], AP1_2_XYZ_MAT[1][1], AP1_2_XYZ_MAT[2][1]]
TINY = 1e-10


def rgb_2_saturation(rgb):
    mx = ctl_max(rgb[0], ctl_max(rgb[1], rgb[2]))
    mn = ctl_min(rgb[0], ctl_min(rgb[1], rgb[2]))
    return (ctl_max(mx, TINY) - ctl_max(mn, TINY)) / ctl_max(mx, 1e-2)


# --- ACESlib.RRT_Common ---

RRT_GLOW_GAIN = 0.05
RRT_GLOW_MID = 0.08
RRT_RED_SCALE = 0.82
RRT_RED_PIVOT = 0.03
RRT_RED_HUE = 0.0
RRT_RED_WIDTH = 135.0
RRT_SAT_FACTOR = 0.96
RRT_SAT_MAT = calc_sat_adjust_matrix(RRT_SAT_FACTOR, AP1_RGB2Y)


def glow_fwd(ycIn, glowGainIn, glowMid):
    if ycIn <= 2.0 / 3.0 * glowMid:
        return glowGainIn
    elif ycIn >= 2.0 * glowMid:
        return 0.0
    return glowGainIn * (glowMid / ycIn - 1.0 / 2.0)


def sigmoid_shaper(x):
    t = ctl_max(1.0 - abs(x / 2.0), 0.0)
    y = 1.0 + sign(x) * (1.0 - t * t)
    return y / 2.0


def cubic_basis_shaper(x, w):
    M = [[-1.0 / 6, 3.0 / 6, -3.0 / 6, 1.0 / 6],
         [3.0 / 6, -6.0 / 6, 3.0 / 6, 0.0 / 6],
         [-3.0 / 6, 0.0 / 6, 3.0 / 6, 0.0 / 6],
         [1.0 / 6, 4.0 / 6, 1.0 / 6, 0.0 / 6]]
    knots = [-w / 2.0, -w / 4.0, 0.0, w / 4.0, w / 2.0]
    y = 0.0
    if x > knots[0] and x < knots[4]:
        knot_coord = (x - knots[0]) * 4.0 / w
        j = int(knot_coord)
        t = knot_coord - j
        mono = [t * t * t, t * t, t, 1.0]
        col = {3: 0, 2: 1, 1: 2, 0: 3}.get(j)
        if col is not None:
            y = sum(mono[k] * M[k][col] for k in range(4))
    return y * 3 / 2.0


def center_hue(hue, centerH):
    hueCentered = hue - centerH
    if hueCentered < -180.0:
        hueCentered = hueCentered + 360.0
    elif hueCentered > 180.0:
        hueCentered = hueCentered - 360.0
    return hueCentered


def rrt_sweeteners(inp):
    aces = list(inp)
    saturation = rgb_2_saturation(aces)
    ycIn = rgb_2_yc(aces)
    s = sigmoid_shaper((saturation - 0.4) / 0.2)
    addedGlow = 1.0 + glow_fwd(ycIn, RRT_GLOW_GAIN * s, RRT_GLOW_MID)
    aces = [addedGlow * x for x in aces]
    hue = rgb_2_hue(aces)
    centeredHue = center_hue(hue, RRT_RED_HUE)
    hueWeight = cubic_basis_shaper(centeredHue, RRT_RED_WIDTH)
    aces[0] = aces[0] + hueWeight * saturation * (RRT_RED_PIVOT - aces[0]) * (1.0 - RRT_RED_SCALE)
    aces = clamp_f3(aces, 0.0, HALF_POS_INF)
    rgbPre = mult_f3_f44(aces, AP0_2_AP1_MAT)
    rgbPre = clamp_f3(rgbPre, 0.0, HALF_MAX)
    return mult_f3_f33(rgbPre, RRT_SAT_MAT)


# --- ACESlib.Tonescales ---

MB = [[0.5, -1.0, 0.5], [-1.0, 1.0, 0.5], [0.5, 0.0, 0.0]]


class Spline:
    def __init__(self, lo, hi, minp, midp, maxp, slopeLow, slopeHigh, n):
        self.coefsLow, self.coefsHigh = lo, hi
        self.minPoint, self.midPoint, self.maxPoint = minp, midp, maxp
        self.slopeLow, self.slopeHigh, self.n = slopeLow, slopeHigh, n


def segmented_spline_fwd(x, C):
    N_KNOTS_LOW = N_KNOTS_HIGH = C.n
    logx = math.log10(ctl_max(x, HALF_MIN))
    if logx <= math.log10(C.minPoint[0]):
        logy = logx * C.slopeLow + (math.log10(C.minPoint[1]) - C.slopeLow * math.log10(C.minPoint[0]))
    elif logx > math.log10(C.minPoint[0]) and logx < math.log10(C.midPoint[0]):
        knot_coord = (N_KNOTS_LOW - 1) * (logx - math.log10(C.minPoint[0])) / (
            math.log10(C.midPoint[0]) - math.log10(C.minPoint[0]))
        j = int(knot_coord)
        t = knot_coord - j
        cf = [C.coefsLow[j], C.coefsLow[j + 1], C.coefsLow[j + 2]]
        m = mult_f3_f33(cf, MB)
        logy = t * t * m[0] + t * m[1] + m[2]
    elif logx >= math.log10(C.midPoint[0]) and logx < math.log10(C.maxPoint[0]):
        knot_coord = (N_KNOTS_HIGH - 1) * (logx - math.log10(C.midPoint[0])) / (
            math.log10(C.maxPoint[0]) - math.log10(C.midPoint[0]))
        j = int(knot_coord)
        t = knot_coord - j
        cf = [C.coefsHigh[j], C.coefsHigh[j + 1], C.coefsHigh[j + 2]]
        m = mult_f3_f33(cf, MB)
        logy = t * t * m[0] + t * m[1] + m[2]
    else:
        logy = logx * C.slopeHigh + (math.log10(C.maxPoint[1]) - C.slopeHigh * math.log10(C.maxPoint[0]))
    return pow10(logy)


RRT_PARAMS = Spline(
    [-4.0000000000, -4.0000000000, -3.1573765773, -0.4852499958, 1.8477324706, 1.8477324706],
    [-0.7185482425, 2.0810307172, 3.6681241237, 4.0000000000, 4.0000000000, 4.0000000000],
    (0.18 * math.pow(2.0, -15), 0.0001), (0.18, 4.8), (0.18 * math.pow(2.0, 18), 10000.0), 0.0, 0.0, 4)


def segmented_spline_c5_fwd(x):
    return segmented_spline_fwd(x, RRT_PARAMS)


ODT_48nits = Spline(
    [-1.6989700043, -1.6989700043, -1.4779000000, -1.2291000000, -0.8648000000, -0.4480000000,
     0.0051800000, 0.4511080334, 0.9113744414, 0.9113744414],
    [0.5154386965, 0.8470437783, 1.1358000000, 1.3802000000, 1.5197000000, 1.5985000000,
     1.6467000000, 1.6746091357, 1.6878733390, 1.6878733390],
    (segmented_spline_c5_fwd(0.18 * math.pow(2.0, -6.5)), 0.02),
    (segmented_spline_c5_fwd(0.18), 4.8),
    (segmented_spline_c5_fwd(0.18 * math.pow(2.0, 6.5)), 48.0), 0.0, 0.04, 8)


def segmented_spline_c9_fwd(x):
    return segmented_spline_fwd(x, ODT_48nits)


# --- ACESlib.ODT_Common ---

CINEMA_WHITE = 48.0
CINEMA_BLACK = pow10(math.log10(0.02))
DIM_SURROUND_GAMMA = 0.9811
ODT_SAT_FACTOR = 0.93
ODT_SAT_MAT = calc_sat_adjust_matrix(ODT_SAT_FACTOR, AP1_RGB2Y)
D60_2_D65_CAT = calculate_cat_matrix(AP0[3], REC709_PRI[3])


def Y_2_linCV(Y, Ymax, Ymin):
    return (Y - Ymin) / (Ymax - Ymin)


def linCV_2_Y(linCV, Ymax, Ymin):
    return linCV * (Ymax - Ymin) + Ymin


def darkSurround_to_dimSurround(linearCV):
    XYZ = mult_f3_f44(linearCV, AP1_2_XYZ_MAT)
    xyY = XYZ_2_xyY(XYZ)
    xyY[2] = clamp(xyY[2], 0.0, HALF_POS_INF)
    xyY[2] = math.pow(xyY[2], DIM_SURROUND_GAMMA)
    XYZ = xyY_2_XYZ(xyY)
    return mult_f3_f44(XYZ, XYZ_2_AP1_MAT)


# --- ACESlib.SSTS ---


class TsParams:
    pass


MIN_STOP_SDR, MAX_STOP_SDR, MIN_STOP_RRT, MAX_STOP_RRT = -6.5, 6.5, -15.0, 18.0
MIN_LUM_SDR, MAX_LUM_SDR, MIN_LUM_RRT, MAX_LUM_RRT = 0.02, 48.0, 0.0001, 10000.0


def lookup_ACESmin(minLum):
    t = [[math.log10(MIN_LUM_RRT), MIN_STOP_RRT], [math.log10(MIN_LUM_SDR), MIN_STOP_SDR]]
    return 0.18 * math.pow(2.0, interpolate1D(t, math.log10(minLum)))


def lookup_ACESmax(maxLum):
    t = [[math.log10(MAX_LUM_SDR), MAX_STOP_SDR], [math.log10(MAX_LUM_RRT), MAX_STOP_RRT]]
    return 0.18 * math.pow(2.0, interpolate1D(t, math.log10(maxLum)))


def init_coefsLow(L, M):
    c = [0.0] * 5
    k = (math.log10(M[0]) - math.log10(L[0])) / 3.0
    c[0] = (L[2] * (math.log10(L[0]) - 0.5 * k)) + (math.log10(L[1]) - L[2] * math.log10(L[0]))
    c[1] = (L[2] * (math.log10(L[0]) + 0.5 * k)) + (math.log10(L[1]) - L[2] * math.log10(L[0]))
    c[3] = (M[2] * (math.log10(M[0]) - 0.5 * k)) + (math.log10(M[1]) - M[2] * math.log10(M[0]))
    c[4] = (M[2] * (math.log10(M[0]) + 0.5 * k)) + (math.log10(M[1]) - M[2] * math.log10(M[0]))
    pct = interpolate1D([[MIN_STOP_RRT, 0.18], [MIN_STOP_SDR, 0.35]], log2(L[0] / 0.18))
    c[2] = math.log10(L[1]) + pct * (math.log10(M[1]) - math.log10(L[1]))
    return c


def init_coefsHigh(M, X):
    c = [0.0] * 5
    k = (math.log10(X[0]) - math.log10(M[0])) / 3.0
    c[0] = (M[2] * (math.log10(M[0]) - 0.5 * k)) + (math.log10(M[1]) - M[2] * math.log10(M[0]))
    c[1] = (M[2] * (math.log10(M[0]) + 0.5 * k)) + (math.log10(M[1]) - M[2] * math.log10(M[0]))
    c[3] = (X[2] * (math.log10(X[0]) - 0.5 * k)) + (math.log10(X[1]) - X[2] * math.log10(X[0]))
    c[4] = (X[2] * (math.log10(X[0]) + 0.5 * k)) + (math.log10(X[1]) - X[2] * math.log10(X[0]))
    pct = interpolate1D([[MAX_STOP_SDR, 0.89], [MAX_STOP_RRT, 0.90]], log2(X[0] / 0.18))
    c[2] = math.log10(M[1]) + pct * (math.log10(X[1]) - math.log10(M[1]))
    return c


def shift(v, expShift):
    return math.pow(2.0, (log2(v) - expShift))


def init_TsParams(minLum, maxLum, expShift=0.0):
    MIN_PT = [lookup_ACESmin(minLum), minLum, 0.0]
    MID_PT = [0.18, 4.8, 1.55]
    MAX_PT = [lookup_ACESmax(maxLum), maxLum, 0.0]
    cLow = init_coefsLow(MIN_PT, MID_PT)
    cHigh = init_coefsHigh(MID_PT, MAX_PT)
    MIN_PT[0] = shift(lookup_ACESmin(minLum), expShift)
    MID_PT[0] = shift(0.18, expShift)
    MAX_PT[0] = shift(lookup_ACESmax(maxLum), expShift)
    P = TsParams()
    P.Min, P.Mid, P.Max = MIN_PT, MID_PT, MAX_PT
    P.coefsLow = cLow + [cLow[4]]
    P.coefsHigh = cHigh + [cHigh[4]]
    return P


def ssts(x, C):
    N = 4
    logx = math.log10(ctl_max(x, HALF_MIN))
    if logx <= math.log10(C.Min[0]):
        logy = logx * C.Min[2] + (math.log10(C.Min[1]) - C.Min[2] * math.log10(C.Min[0]))
    elif logx > math.log10(C.Min[0]) and logx < math.log10(C.Mid[0]):
        kc = (N - 1) * (logx - math.log10(C.Min[0])) / (math.log10(C.Mid[0]) - math.log10(C.Min[0]))
        j = int(kc)
        t = kc - j
        m = mult_f3_f33([C.coefsLow[j], C.coefsLow[j + 1], C.coefsLow[j + 2]], MB)
        logy = t * t * m[0] + t * m[1] + m[2]
    elif logx >= math.log10(C.Mid[0]) and logx < math.log10(C.Max[0]):
        kc = (N - 1) * (logx - math.log10(C.Mid[0])) / (math.log10(C.Max[0]) - math.log10(C.Mid[0]))
        j = int(kc)
        t = kc - j
        m = mult_f3_f33([C.coefsHigh[j], C.coefsHigh[j + 1], C.coefsHigh[j + 2]], MB)
        logy = t * t * m[0] + t * m[1] + m[2]
    else:
        logy = logx * C.Max[2] + (math.log10(C.Max[1]) - C.Max[2] * math.log10(C.Max[0]))
    return pow10(logy)


def inv_ssts(y, C):
    KNOT_INC_LOW = (math.log10(C.Mid[0]) - math.log10(C.Min[0])) / 3.0
    KNOT_INC_HIGH = (math.log10(C.Max[0]) - math.log10(C.Mid[0])) / 3.0
    KL = [(C.coefsLow[i] + C.coefsLow[i + 1]) / 2.0 for i in range(4)]
    KH = [(C.coefsHigh[i] + C.coefsHigh[i + 1]) / 2.0 for i in range(4)]
    logy = math.log10(ctl_max(y, 1e-10))
    if logy <= math.log10(C.Min[1]):
        logx = math.log10(C.Min[0])
    elif logy > math.log10(C.Min[1]) and logy <= math.log10(C.Mid[1]):
        if KL[0] < logy <= KL[1]:
            j = 0
        elif KL[1] < logy <= KL[2]:
            j = 1
        elif KL[2] < logy <= KL[3]:
            j = 2
        cf = C.coefsLow[j:j + 3]
        a, b, c = mult_f3_f33(cf, MB)
        c = c - logy
        d = math.sqrt(b * b - 4.0 * a * c)
        t = (2.0 * c) / (-d - b)
        logx = math.log10(C.Min[0]) + (t + j) * KNOT_INC_LOW
    elif logy > math.log10(C.Mid[1]) and logy < math.log10(C.Max[1]):
        if KH[0] <= logy <= KH[1]:
            j = 0
        elif KH[1] < logy <= KH[2]:
            j = 1
        elif KH[2] < logy <= KH[3]:
            j = 2
        cf = C.coefsHigh[j:j + 3]
        a, b, c = mult_f3_f33(cf, MB)
        c = c - logy
        d = math.sqrt(b * b - 4.0 * a * c)
        t = (2.0 * c) / (-d - b)
        logx = math.log10(C.Mid[0]) + (t + j) * KNOT_INC_HIGH
    else:
        logx = math.log10(C.Max[0])
    return pow10(logx)


# --- ACESlib.OutputTransforms ---


def limit_to_primaries(XYZ, LIMITING_PRI):
    rgb = mult_f3_f44(XYZ, XYZtoRGB(LIMITING_PRI, 1.0))
    return mult_f3_f44(clamp_f3(rgb, 0.0, 1.0), RGBtoXYZ(LIMITING_PRI, 1.0))


def outputTransform_linear(inp, Y_MIN, Y_MID, Y_MAX, DISPLAY_PRI, LIMITING_PRI):
    """outputTransform up to the clamp before the EOTF (SURROUND 0, no D60
    sim); returns the XYZ after the CAT and the display linearCV."""
    PARAMS_DEFAULT = init_TsParams(Y_MIN, Y_MAX)
    expShift = log2(inv_ssts(Y_MID, PARAMS_DEFAULT)) - log2(0.18)
    PARAMS = init_TsParams(Y_MIN, Y_MAX, expShift)
    rgbPre = rrt_sweeteners(inp)
    rgbPost = [ssts(x, PARAMS) for x in rgbPre]
    linearCV = [Y_2_linCV(x, Y_MAX, Y_MIN) for x in rgbPost]
    XYZ = mult_f3_f44(linearCV, AP1_2_XYZ_MAT)
    XYZ = limit_to_primaries(XYZ, LIMITING_PRI)
    if DISPLAY_PRI[3][0] != AP0[3][0] and DISPLAY_PRI[3][1] != AP0[3][1]:
        XYZ = mult_f3_f33(XYZ, D60_2_D65_CAT)
    linearCV = mult_f3_f44(XYZ, XYZtoRGB(DISPLAY_PRI, 1.0))
    return XYZ, clamp_f3(linearCV, 0.0, HALF_POS_INF)


def rrtodt_pq(inp, Y_MIN, Y_MID, Y_MAX, PRI):
    _, linearCV = outputTransform_linear(inp, Y_MIN, Y_MID, Y_MAX, PRI, PRI)
    # STRETCH_BLACK
    return [Y_2_ST2084(clamp(linCV_2_Y(x, Y_MAX, 0.0), 0.0, HALF_POS_INF)) for x in linearCV]


def scrgb(inp, Y_MIN, Y_MID, Y_MAX):
    XYZ, _ = outputTransform_linear(inp, Y_MIN, Y_MID, Y_MAX, REC2020_PRI, REC2020_PRI)
    rgb = mult_f3_f44(XYZ, XYZtoRGB(REC709_PRI, 1.0))
    return [linCV_2_Y(x, Y_MAX, 0.0) / 80.0 for x in rgb]


# --- RRT.ctl and the SDR ODTs ---


def rrt(aces):
    rgbPre = rrt_sweeteners(aces)
    rgbPost = [segmented_spline_c5_fwd(x) for x in rgbPre]
    return mult_f3_f44(rgbPost, AP1_2_AP0_MAT)


def odt_sdr_linear(oces):
    rgbPre = mult_f3_f44(oces, AP0_2_AP1_MAT)
    rgbPost = [segmented_spline_c9_fwd(x) for x in rgbPre]
    linearCV = [Y_2_linCV(x, CINEMA_WHITE, CINEMA_BLACK) for x in rgbPost]
    linearCV = darkSurround_to_dimSurround(linearCV)
    linearCV = mult_f3_f33(linearCV, ODT_SAT_MAT)
    XYZ = mult_f3_f44(linearCV, AP1_2_XYZ_MAT)
    XYZ = mult_f3_f33(XYZ, D60_2_D65_CAT)
    linearCV = mult_f3_f44(XYZ, XYZtoRGB(REC709_PRI, 1.0))
    return clamp_f3(linearCV, 0.0, 1.0)


# --- LMT.Academy.BlueLightArtifactFix ---

correctionMatrix = [[0.9404372683, 0.0083786969, 0.0005471261],
                    [-0.0183068787, 0.8286599939, -0.0008833746],
                    [0.0778696104, 0.1629613092, 1.0003362486]]

# --- rayd's inputs, outputs and remap ---

SPACES = {"ap0": AP0, "acescg": AP1, "rec709": REC709_PRI, "rec2020": REC2020_PRI}
DISPLAY_PRI = {"sdr-srgb": REC709_PRI, "sdr-rec709": REC709_PRI, "hdr10-1000": REC2020_PRI,
               "hdr10-2000": REC2020_PRI, "hdr10-4000": REC2020_PRI, "p3d65-pq-1000": P3D65_PRI,
               "scrgb": REC709_PRI}
Y_MAX_OF = {"hdr10-1000": 1000.0, "hdr10-2000": 2000.0, "hdr10-4000": 4000.0,
            "p3d65-pq-1000": 1000.0, "scrgb": 1000.0}


def to_ap0(space, rgb):
    m = calculate_rgb_to_rgb_matrix(SPACES[space], AP0)
    return mult_f3_f33(rgb, m)


def transform(space, display, fix, ys, rgb, remap=None):
    aces = to_ap0(space, rgb)
    lmt = mult_f3_f33(aces, correctionMatrix)
    aces = [(1 - fix) * a + fix * b for a, b in zip(aces, lmt)]
    y_min, y_mid, y_max = ys
    if display in ("sdr-srgb", "sdr-rec709"):
        lin = odt_sdr_linear(rrt(aces))
        if display == "sdr-srgb":
            out = [moncurve_r(x, 2.4, 0.055) for x in lin]
            dec = lambda v: moncurve_f(v, 2.4, 0.055)
            enc = lambda v: moncurve_r(v, 2.4, 0.055)
        else:
            out = [bt1886_r(x, 2.4, 1.0, 0.0) for x in lin]
            dec = lambda v: bt1886_f(v, 2.4, 1.0, 0.0)
            enc = lambda v: bt1886_r(v, 2.4, 1.0, 0.0)
        lo, hi = 0.0, 1.0
    elif display == "scrgb":
        out = scrgb(aces, y_min, y_mid, y_max)
        dec = enc = lambda v: v
        lo, hi = -HALF_POS_INF, HALF_POS_INF
    else:
        out = rrtodt_pq(aces, y_min, y_mid, y_max, DISPLAY_PRI[display])
        dec, enc = ST2084_2_Y, Y_2_ST2084
        lo, hi = 0.0, HALF_POS_INF
    if remap is not None:
        m = calculate_rgb_to_rgb_matrix(DISPLAY_PRI[display], remap)
        lin = mult_f3_f33([dec(v) for v in out], m)
        out = [enc(clamp(v, lo, hi)) for v in lin]
    return out


def check_matrices():
    """The CTL-shaped matrices against shared/notes/color.md (c)."""
    want_ap0_ap1 = [[1.4514393161, -0.2365107469, -0.2149285693],
                    [-0.0765537734, 1.1762296998, -0.0996759264],
                    [0.0083161484, -0.0060324498, 0.9977163014]]
    got = transpose([r[:3] for r in AP0_2_AP1_MAT[:3]])
    assert all(abs(got[i][j] - want_ap0_ap1[i][j]) < 2e-10 for i in range(3) for j in range(3)), got
    want_cat = [[0.9872240087, -0.0061132286, 0.0159532883],
                [-0.0075983718, 1.0018614847, 0.0053300358],
                [0.0030725771, -0.0050959615, 1.0816806031]]
    got = transpose(D60_2_D65_CAT)
    assert all(abs(got[i][j] - want_cat[i][j]) < 2e-10 for i in range(3) for j in range(3)), got
    want_709_ap0 = [[0.4396329819, 0.3829886982, 0.1773783199],
                    [0.0897764430, 0.8134394287, 0.0967841283],
                    [0.0175411704, 0.1115465533, 0.8709122763]]
    got = transpose(calculate_rgb_to_rgb_matrix(REC709_PRI, AP0))
    assert all(abs(got[i][j] - want_709_ap0[i][j]) < 2e-10 for i in range(3) for j in range(3)), got


def main():
    check_matrices()
    here = os.path.dirname(os.path.abspath(__file__))
    rows = []
    with open(os.path.join(here, "..", "data", "aces_ocio_ref.txt")) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            w = line.split()
            rows.append((w[0], w[1], float(w[2]), [float(x) for x in w[3:6]]))
    colours = [r[3] for r in rows if r[0] == "ap0" and r[1] == "sdr-srgb" and r[2] == 0]

    print("# ACES output transforms by tests/tools/aces_ctl_ref.py, a line-by-line "
          "restatement of the aces-dev CTL in double (see there).")
    print("# space display blue_fix y_min y_mid y_max remap(rx,ry,gx,gy,bx,by,wx,wy|-) "
          "r g b -> out_r out_g out_b")

    def emit(space, display, fix, rgb, ys=None, remap=None):
        if ys is None:
            ys = (0.0001, 15.0, Y_MAX_OF.get(display, 1000.0))
        out = transform(space, display, fix, ys, rgb, remap)
        rm = "-" if remap is None else ",".join("%.17g" % v for p in remap for v in p)
        print("%s %s %.17g %.17g %.17g %.17g %s %.17g %.17g %.17g %.17g %.17g %.17g"
              % (space, display, fix, ys[0], ys[1], ys[2], rm, rgb[0], rgb[1], rgb[2],
                 out[0], out[1], out[2]))

    for space, display, fix, rgb in rows:
        emit(space, display, fix, rgb)
    sub = colours[::4]
    for rgb in sub:
        emit("rec2020", "sdr-srgb", 0.0, rgb)
        emit("rec2020", "hdr10-1000", 0.0, rgb)
        emit("ap0", "hdr10-4000", 0.25, rgb)
        emit("ap0", "hdr10-1000", 0.0, rgb, (0.001, 10.0, 600.0))
        emit("ap0", "p3d65-pq-1000", 0.0, rgb, (0.005, 20.0, 1500.0))
        emit("ap0", "scrgb", 0.0, rgb, (0.0001, 12.0, 400.0))
        emit("acescg", "hdr10-2000", 0.0, rgb, (1e-5, 18.0, 10000.0))
    adobe = ((0.64, 0.33), (0.21, 0.71), (0.15, 0.06), (0.3127, 0.3290))
    p3d60 = ((0.680, 0.320), (0.265, 0.690), (0.150, 0.060), (0.32168, 0.33767))
    for rgb in colours[::8]:
        emit("ap0", "sdr-srgb", 0.0, rgb, remap=adobe)
        emit("ap0", "sdr-rec709", 0.0, rgb, remap=p3d60)
        emit("ap0", "hdr10-1000", 0.0, rgb, remap=P3D65_PRI)
        emit("rec709", "scrgb", 0.0, rgb, remap=REC2020_PRI)


if __name__ == "__main__":
    main()
