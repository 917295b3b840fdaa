// Native Intel Embree baseline for obscura's ray-traced AO (issue 26, item 4).
//
// What it measures: the per-ray speed of Embree 3's own occlusion queries (rtcOccluded1 per
// ray, or the rtcOccluded1M / rtcOccluded16 stream and packet APIs) on the ray-traced AO of
// data/reference/README.md, from C++ with no Python in the way: the trace time of all of a
// mesh's rays (std::chrono::steady_clock around the trace only; ray generation happens inside
// the timed loop, vertex by vertex, as obscura's does, unless --pregenerate), the scene build
// (rtcCommitScene) timed separately, the minimum over --repeats.
//
// The convention (data/reference/README.md, as bench/embree_ao.py's docstring spells it out):
// - OBJ: `v` lines in order; faces fan-triangulated from their first vertex, tokens v, v/vt,
//   v//vn, v/vt/vn, negative indices relative to the `v` lines before the face; triangles with
//   a repeated index dropped.
// - Vertex normal = normalize(sum of cross(b - a, c - a)); unused and zero-normal vertices NaN.
// - L = bounding-box diagonal of all vertices; rays start at p + 1e-4 L n, tnear = 0,
//   tfar = R (inf, or L/12). Two-sided triangles.
// - Directions: the N-point Hammersley set (i/N, radical inverse of i) as 32-bit fractions,
//   XOR a per-vertex 32-bit digital shift pair, polar map to the disk (r = sqrt(u0),
//   phi = 2 pi u1), Malley's lift z = sqrt(1 - u0), the frame of Duff et al. (JCGT 2017).
// - Value = (rays that hit nothing) / N, one f32 per vertex.
//
// Where the shift comes from (--shift):
// - `obscura` (default): obscura's own, ported from crates/obscura/src/sampling.rs and
//   element.rs so that a value can be compared with obscura's bit for bit: everything in
//   obscura's normalized frame ((p - c)/L, c the box centre; the offset is then 1e-4 and the
//   range R/L, the same definition in other units), the receiver key a SplitMix64 chain over
//   the seed and the f32 bits of the position and normal, the shift its two halves, the
//   sine and cosine by obscura's quarter-turn Taylor polynomials, the same f64 operations in
//   the same order, rounded to f32 where obscura rounds.
// - `reference`: the reference's: NumPy's PCG64 seeded by SeedSequence(--seed, default
//   12345), one `integers(0, 2**32)` pair per input vertex, and bench/embree_ao.py's arithmetic
//   in mesh units (libm cos/sin, NumPy's summation orders). Meant for the check against
//   data/reference/ at 4096 rays.
//
// Build: g++ -O3 -march=native -std=c++17 -pthread -ffp-contract=off embree_ao.cpp -lembree3
// (-ffp-contract=off: no fused multiply-add, so the f64 arithmetic rounds as obscura's Rust
// and NumPy's do.) bench/native/run.sh builds and runs it.

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& msg) {
    std::fprintf(stderr, "embree_ao: %s\n", msg.c_str());
    std::exit(2);
}

// --- OBJ ----------------------------------------------------------------------------------

struct Mesh {
    std::vector<double> pos;      // 3 per vertex, `v` order
    std::vector<uint32_t> tri;    // 3 per triangle
    size_t vertices() const { return pos.size() / 3; }
    size_t triangles() const { return tri.size() / 3; }
};

bool is_blank(char c) { return c == ' ' || c == '\t'; }

// Reads the OBJ per the convention above. Lines whose first token is exactly `v` or `f` count;
// everything else (vn, vt, o, g, s, usemtl, comments) is skipped.
Mesh load_obj(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) die("cannot read " + path);
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Mesh m;
    std::vector<long> face;
    size_t i = 0, n = data.size();
    while (i < n) {
        size_t end = data.find('\n', i);
        if (end == std::string::npos) end = n;
        const char* s = data.c_str() + i;
        size_t len = end - i;
        if (len >= 2 && s[0] == 'v' && is_blank(s[1])) {
            char* p = const_cast<char*>(s + 1);
            double xyz[3];
            for (int a = 0; a < 3; a++) {
                char* q;
                xyz[a] = std::strtod(p, &q);
                if (q == p) die(path + ": bad v line");
                p = q;
            }
            m.pos.insert(m.pos.end(), xyz, xyz + 3);
        } else if (len >= 2 && s[0] == 'f' && is_blank(s[1])) {
            face.clear();
            const char* p = s + 1;
            const char* e = s + len;
            while (p < e) {
                while (p < e && (is_blank(*p) || *p == '\r')) p++;
                if (p >= e) break;
                char* q;
                long v = std::strtol(p, &q, 10);
                if (q == p) die(path + ": bad face token");
                if (v == 0) die(path + ": a face index is 0");
                if (v < 0) v += static_cast<long>(m.vertices()) + 1;  // relative to the v lines so far
                face.push_back(v - 1);
                p = q;
                while (p < e && !is_blank(*p) && *p != '\r') p++;  // /vt/vn
            }
            for (size_t j = 1; j + 1 < face.size(); j++) {
                long a = face[0], b = face[j], c = face[j + 1];
                if (a == b || b == c || a == c) continue;
                m.tri.push_back(static_cast<uint32_t>(a));
                m.tri.push_back(static_cast<uint32_t>(b));
                m.tri.push_back(static_cast<uint32_t>(c));
                if (a < 0 || b < 0 || c < 0) die(path + ": face index out of range");
            }
        }
        i = end + 1;
    }
    for (uint32_t x : m.tri)
        if (x >= m.vertices()) die(path + ": face index out of range");
    return m;
}

// --- hashes -------------------------------------------------------------------------------

// SplitMix64's finalizer (Steele, Lea & Flood 2014), as crates/obscura/src/sampling.rs has it.
uint64_t splitmix64(uint64_t x) {
    uint64_t z = x + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

uint32_t f32_bits(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

// obscura's sampling::receiver_key: the seed and the f32 bits of position and normal (-0 as +0).
uint64_t receiver_key(uint64_t seed, const float p[3], const float n[3]) {
    auto word = [](float a, float b) {
        return static_cast<uint64_t>(f32_bits(a + 0.0f)) |
               (static_cast<uint64_t>(f32_bits(b + 0.0f)) << 32);
    };
    uint64_t h = splitmix64(seed);
    for (uint64_t w : {word(p[0], p[1]), word(p[2], n[0]), word(n[1], n[2])}) h = splitmix64(h ^ w);
    return h;
}

// NumPy's SeedSequence (pool of 4 words) and PCG64 (XSL-RR 128/64), enough to reproduce
// `np.random.default_rng(seed).integers(0, 1 << 32, size=(V, 2), dtype=np.uint64)`: for that
// range NumPy takes one next_uint32 per value, the low then the high half of a 64-bit output.
struct Pcg64 {
    using u128 = unsigned __int128;
    u128 state = 0, inc = 0;
    bool has32 = false;
    uint32_t buffered = 0;

    static constexpr uint32_t INIT_A = 0x43b0d7e5, MULT_A = 0x931e8875;
    static constexpr uint32_t INIT_B = 0x8b51f9dd, MULT_B = 0x58f38ded;
    static constexpr uint32_t MIX_MULT_L = 0xca01f9dd, MIX_MULT_R = 0x4973f715;

    static uint32_t hashmix(uint32_t value, uint32_t& hc) {
        value ^= hc;
        hc *= MULT_A;
        value *= hc;
        value ^= value >> 16;
        return value;
    }
    static uint32_t mix(uint32_t x, uint32_t y) {
        uint32_t r = MIX_MULT_L * x - MIX_MULT_R * y;
        r ^= r >> 16;
        return r;
    }
    static u128 mult() { return (static_cast<u128>(2549297995355413924ull) << 64) | 4865540595714422341ull; }
    void step() { state = state * mult() + inc; }

    explicit Pcg64(uint64_t seed) {
        // The seed as 32-bit words, least significant first (at least one).
        std::vector<uint32_t> entropy;
        do {
            entropy.push_back(static_cast<uint32_t>(seed));
            seed >>= 32;
        } while (seed);
        uint32_t pool[4];
        uint32_t hc = INIT_A;
        for (size_t k = 0; k < 4; k++) pool[k] = hashmix(k < entropy.size() ? entropy[k] : 0, hc);
        for (size_t s = 0; s < 4; s++)
            for (size_t d = 0; d < 4; d++)
                if (s != d) pool[d] = mix(pool[d], hashmix(pool[s], hc));
        for (size_t s = 4; s < entropy.size(); s++)
            for (size_t d = 0; d < 4; d++) pool[d] = mix(pool[d], hashmix(entropy[s], hc));
        // generate_state(4, uint64): 8 words, viewed as 4 little-endian u64.
        uint32_t w[8];
        uint32_t hb = INIT_B;
        for (int k = 0; k < 8; k++) {
            uint32_t v = pool[k % 4];
            v ^= hb;
            hb *= MULT_B;
            v *= hb;
            v ^= v >> 16;
            w[k] = v;
        }
        uint64_t q[4];
        for (int k = 0; k < 4; k++) q[k] = static_cast<uint64_t>(w[2 * k]) | (static_cast<uint64_t>(w[2 * k + 1]) << 32);
        u128 s = (static_cast<u128>(q[0]) << 64) | q[1];
        u128 i = (static_cast<u128>(q[2]) << 64) | q[3];
        state = 0;
        inc = (i << 1) | 1;
        step();
        state += s;
        step();
    }
    uint64_t next64() {
        step();
        uint64_t hi = static_cast<uint64_t>(state >> 64), lo = static_cast<uint64_t>(state);
        unsigned rot = static_cast<unsigned>(state >> 122);
        uint64_t x = hi ^ lo;
        return (x >> rot) | (x << ((64 - rot) & 63));
    }
    uint32_t next32() {
        if (has32) {
            has32 = false;
            return buffered;
        }
        uint64_t v = next64();
        has32 = true;
        buffered = static_cast<uint32_t>(v >> 32);
        return static_cast<uint32_t>(v);
    }
};

// --- obscura's trigonometry (sampling.rs) ---------------------------------------------------

void sin_cos_quarter(double phi, double& s, double& c) {
    double p2 = phi * phi;
    s = phi * (1.0 - p2 / 6.0 * (1.0 - p2 / 20.0 * (1.0 - p2 / 42.0 * (1.0 - p2 / 72.0 * (1.0 - p2 / 110.0)))));
    c = 1.0 - p2 / 2.0 *
                  (1.0 - p2 / 12.0 *
                             (1.0 - p2 / 30.0 * (1.0 - p2 / 56.0 * (1.0 - p2 / 90.0 * (1.0 - p2 / 132.0)))));
}

// (cos, sin) of 2 pi u, reduced to the nearest quarter turn exactly in u.
void cos_sin_turns(double u, double& cos_out, double& sin_out) {
    double turns = 4.0 * u;
    double k = std::floor(turns + 0.5);
    double s, c;
    sin_cos_quarter((turns - k) * 1.57079632679489661923132169163975144, s, c);
    int64_t q = static_cast<int64_t>(k) & 3;
    double cs = (q & 1) ? s : c;
    double sn = (q & 1) ? c : s;
    cos_out = (q == 1 || q == 2) ? -cs : cs;
    sin_out = q >= 2 ? -sn : sn;
}

uint32_t reverse_bits(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
}

// --- the prepared scene inputs ---------------------------------------------------------------

enum class Shift { Obscura, Reference };

struct Receivers {
    std::vector<float> scene_pos;  // 3 per input vertex: the triangle corners Embree gets
    std::vector<float> scene_tri;  // 9 per triangle when corners are rounded per triangle (obscura)
    std::vector<uint32_t> vertex;  // input vertex of each receiver
    std::vector<float> org;        // 3 per receiver
    std::vector<double> n, t, b;   // 3 per receiver: the frame the directions are built in
    std::vector<uint32_t> shift;   // 2 per receiver
    float tfar = std::numeric_limits<float>::infinity();
    double L = 0.0;
};

double f64max(double a, double b) { return std::fmax(a, b); }

// obscura: Elements::from_mesh (normalized frame), normalized_triangles, the ray origin of
// rays/trace.rs, the key of sampling.rs, VertexSampler::new's frame.
Receivers prepare_obscura(const Mesh& m, double range_fraction, uint64_t seed) {
    Receivers r;
    size_t V = m.vertices();
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t v = 0; v < V; v++)
        for (int a = 0; a < 3; a++) {
            lo[a] = std::fmin(lo[a], m.pos[3 * v + a]);
            hi[a] = std::fmax(hi[a], m.pos[3 * v + a]);
        }
    double center[3] = {0, 0, 0}, half = 0.0;
    if (V) {
        for (int a = 0; a < 3; a++) center[a] = 0.5 * lo[a] + 0.5 * hi[a];
        // math::diagonal_length(lo / 2, hi / 2)
        double d[3];
        for (int a = 0; a < 3; a++) d[a] = 0.5 * hi[a] - 0.5 * lo[a];
        double mx = f64max(f64max(std::fabs(d[0]), std::fabs(d[1])), std::fabs(d[2]));
        if (mx == 0.0 || !std::isfinite(mx)) half = mx;
        else {
            double x = d[0] / mx, y = d[1] / mx, z = d[2] / mx;
            half = mx * std::sqrt(x * x + y * y + z * z);
        }
    }
    double scale = half > 0.0 ? 2.0 * half : 1.0;
    double divisor = half > 0.0 ? half : 0.5;
    r.L = scale;
    auto local = [&](size_t v, int a) { return (m.pos[3 * v + a] - center[a]) * 0.5 / divisor; };

    std::vector<double> sum(3 * V, 0.0);
    for (size_t k = 0; k < m.triangles(); k++) {
        const uint32_t* t = &m.tri[3 * k];
        double A[3], B[3], C[3];
        for (int a = 0; a < 3; a++) {
            A[a] = local(t[0], a);
            B[a] = local(t[1], a);
            C[a] = local(t[2], a);
        }
        double e1[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]};
        double e2[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
        double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                        e1[0] * e2[1] - e1[1] * e2[0]};
        for (int j = 0; j < 3; j++)
            for (int a = 0; a < 3; a++) sum[3 * t[j] + a] += cr[a];
    }
    for (size_t v = 0; v < V; v++) {
        const double* s = &sum[3 * v];
        double mx = f64max(f64max(std::fabs(s[0]), std::fabs(s[1])), std::fabs(s[2]));
        if (!(mx != 0.0 && std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]))) continue;
        double u[3] = {s[0] / mx, s[1] / mx, s[2] / mx};
        double len = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        float nf[3], pf[3];
        for (int a = 0; a < 3; a++) {
            nf[a] = static_cast<float>(u[a] / len);
            pf[a] = static_cast<float>(local(v, a));
        }
        r.vertex.push_back(static_cast<uint32_t>(v));
        for (int a = 0; a < 3; a++) r.org.push_back(pf[a] + 1e-4f * nf[a]);
        uint64_t key = receiver_key(seed, pf, nf);
        r.shift.push_back(static_cast<uint32_t>(key));
        r.shift.push_back(static_cast<uint32_t>(key >> 32));
        // VertexSampler::new: the f32 normal renormalized in f64, Duff et al.'s frame.
        double n[3] = {nf[0], nf[1], nf[2]};
        double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (double& c : n) c = c / nl;
        double sign = std::copysign(1.0, n[2]);
        double aa = -1.0 / (sign + n[2]);
        double bb = n[0] * n[1] * aa;
        double t[3] = {1.0 + sign * n[0] * n[0] * aa, sign * bb, -sign * n[0]};
        double b[3] = {bb, sign + n[1] * n[1] * aa, -n[1]};
        r.n.insert(r.n.end(), n, n + 3);
        r.t.insert(r.t.end(), t, t + 3);
        r.b.insert(r.b.end(), b, b + 3);
    }
    // normalized_triangles: corners as (p - c) * (1 / L), rounded to f32, per triangle.
    double inv = 1.0 / scale;
    r.scene_tri.reserve(9 * m.triangles());
    for (size_t k = 0; k < m.triangles(); k++)
        for (int j = 0; j < 3; j++)
            for (int a = 0; a < 3; a++)
                r.scene_tri.push_back(static_cast<float>((m.pos[3 * m.tri[3 * k + j] + a] - center[a]) * inv));
    if (range_fraction > 0.0) r.tfar = static_cast<float>(range_fraction * scale / scale);
    return r;
}

// The reference: bench/embree_ao.py's arithmetic in mesh units and NumPy's PCG64 shifts.
Receivers prepare_reference(const Mesh& m, double range_fraction, uint64_t seed) {
    Receivers r;
    size_t V = m.vertices();
    if (V) {
        double lo[3], hi[3];
        for (int a = 0; a < 3; a++) lo[a] = hi[a] = m.pos[a];
        for (size_t v = 0; v < V; v++)
            for (int a = 0; a < 3; a++) {
                lo[a] = std::min(lo[a], m.pos[3 * v + a]);
                hi[a] = std::max(hi[a], m.pos[3 * v + a]);
            }
        double d[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
        r.L = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
    // np.add.at per corner column: every triangle's first corner, then the second, the third.
    std::vector<double> face(3 * m.triangles());
    for (size_t k = 0; k < m.triangles(); k++) {
        const double* A = &m.pos[3 * m.tri[3 * k]];
        const double* B = &m.pos[3 * m.tri[3 * k + 1]];
        const double* C = &m.pos[3 * m.tri[3 * k + 2]];
        double e1[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]};
        double e2[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
        face[3 * k] = e1[1] * e2[2] - e1[2] * e2[1];
        face[3 * k + 1] = e1[2] * e2[0] - e1[0] * e2[2];
        face[3 * k + 2] = e1[0] * e2[1] - e1[1] * e2[0];
    }
    std::vector<double> acc(3 * V, 0.0);
    std::vector<char> used(V, 0);
    for (int j = 0; j < 3; j++)
        for (size_t k = 0; k < m.triangles(); k++) {
            uint32_t v = m.tri[3 * k + j];
            used[v] = 1;
            for (int a = 0; a < 3; a++) acc[3 * v + a] += face[3 * k + a];
        }
    Pcg64 rng(seed);
    std::vector<uint32_t> shifts(2 * V);
    for (auto& s : shifts) s = rng.next32();
    double off = 1e-4 * r.L;
    for (size_t v = 0; v < V; v++) {
        const double* s = &acc[3 * v];
        double len = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
        if (!(used[v] && len > 0.0)) continue;
        double n[3] = {s[0] / len, s[1] / len, s[2] / len};
        r.vertex.push_back(static_cast<uint32_t>(v));
        for (int a = 0; a < 3; a++) r.org.push_back(static_cast<float>(m.pos[3 * v + a] + off * n[a]));
        r.shift.push_back(shifts[2 * v]);
        r.shift.push_back(shifts[2 * v + 1]);
        double sign = n[2] >= 0.0 ? 1.0 : -1.0;
        double aa = -1.0 / (sign + n[2]);
        double bb = n[0] * n[1] * aa;
        double t[3] = {1.0 + sign * (n[0] * n[0]) * aa, sign * bb, -sign * n[0]};
        double b[3] = {bb, sign + (n[1] * n[1]) * aa, -n[1]};
        r.n.insert(r.n.end(), n, n + 3);
        r.t.insert(r.t.end(), t, t + 3);
        r.b.insert(r.b.end(), b, b + 3);
    }
    r.scene_pos.resize(3 * V);
    for (size_t k = 0; k < 3 * V; k++) r.scene_pos[k] = static_cast<float>(m.pos[k]);
    if (range_fraction > 0.0) r.tfar = static_cast<float>(range_fraction * r.L);
    return r;
}

// The N directions of receiver k into dir (3 floats each).
struct Directions {
    Shift shift;
    uint32_t N;
    std::vector<uint32_t> ha, hb;  // the unshifted Hammersley set
    explicit Directions(Shift s, uint32_t n) : shift(s), N(n), ha(n), hb(n) {
        for (uint32_t i = 0; i < n; i++) {
            ha[i] = static_cast<uint32_t>((static_cast<uint64_t>(i) << 32) / n);
            hb[i] = reverse_bits(i);
        }
    }
    void of(const Receivers& r, size_t k, float* dir) const {
        const double* n = &r.n[3 * k];
        const double* t = &r.t[3 * k];
        const double* b = &r.b[3 * k];
        uint32_t s0 = r.shift[2 * k], s1 = r.shift[2 * k + 1];
        const double scale = 1.0 / 4294967296.0;
        for (uint32_t i = 0; i < N; i++) {
            double u0 = static_cast<double>(ha[i] ^ s0) * scale;
            double u1 = static_cast<double>(hb[i] ^ s1) * scale;
            double c, s;
            if (shift == Shift::Obscura) {
                cos_sin_turns(u1, c, s);
            } else {
                double phi = 6.283185307179586 * u1;  // 2.0 * np.pi * u1
                c = std::cos(phi);
                s = std::sin(phi);
            }
            double rr = std::sqrt(u0);
            double x = rr * c, y = rr * s;
            double z = std::sqrt(std::fmax(1.0 - u0, 0.0));
            for (int a = 0; a < 3; a++) dir[3 * i + a] = static_cast<float>(x * t[a] + y * b[a] + z * n[a]);
        }
    }
};

// --- Embree -------------------------------------------------------------------------------

enum class Query { One, Stream, Packet16 };

void on_error(void*, RTCError code, const char* str) {
    std::fprintf(stderr, "embree_ao: Embree error %d: %s\n", static_cast<int>(code), str ? str : "");
    std::exit(3);
}

struct Options {
    std::string mesh;
    uint32_t rays = 64;
    std::string range = "inf";
    double range_fraction = 0.0;  // 0: unlimited
    unsigned threads = 2;
    Query query = Query::One;
    bool robust = true;
    bool coherent = false;
    bool pregenerate = false;
    Shift shift = Shift::Obscura;
    uint64_t seed = 0;
    bool seed_given = false;
    int repeats = 1;
    std::string raw;
    std::string embree_config;
    size_t chunk = 64;  // receivers per scheduling unit
};

const char* usage =
    "usage: embree_ao MESH.obj [--rays N] [--range inf|L/12|r12] [--threads T]\n"
    "                 [--query 1|1M|16] [--scene robust|default] [--context incoherent|coherent]\n"
    "                 [--shift obscura|reference] [--seed S] [--repeats K] [--pregenerate]\n"
    "                 [--raw FILE] [--chunk VERTICES] [--embree-config STR]\n"
    "Bakes per-vertex AO with native Embree and prints one JSON line (see the source's opening\n"
    "comment). Defaults: 64 rays, inf, 2 threads, rtcOccluded1, robust scene, obscura's shift\n"
    "(seed: obscura's default; with --shift reference, 12345), 1 repeat.\n";

Options parse(int argc, char** argv) {
    Options o;
    auto need = [&](int& i) -> std::string {
        if (i + 1 >= argc) die(std::string("missing value for ") + argv[i]);
        return argv[++i];
    };
    for (int i = 1; i < argc; i++) {
        std::string a = argv[i];
        if (a == "-h" || a == "--help") {
            std::fputs(usage, stdout);
            std::exit(0);
        } else if (a == "--rays") o.rays = static_cast<uint32_t>(std::stoul(need(i)));
        else if (a == "--range") {
            o.range = need(i);
            if (o.range == "inf") o.range_fraction = 0.0;
            else if (o.range == "L/12" || o.range == "r12") {
                o.range = "r12";
                o.range_fraction = 1.0 / 12.0;
            } else die("--range: inf, L/12 or r12");
        } else if (a == "--threads") o.threads = static_cast<unsigned>(std::stoul(need(i)));
        else if (a == "--query") {
            std::string q = need(i);
            if (q == "1") o.query = Query::One;
            else if (q == "1M" || q == "1m") o.query = Query::Stream;
            else if (q == "16") o.query = Query::Packet16;
            else die("--query: 1, 1M or 16");
        } else if (a == "--scene") {
            std::string s = need(i);
            if (s == "robust") o.robust = true;
            else if (s == "default") o.robust = false;
            else die("--scene: robust or default");
        } else if (a == "--context") {
            std::string s = need(i);
            if (s == "coherent") o.coherent = true;
            else if (s == "incoherent") o.coherent = false;
            else die("--context: incoherent or coherent");
        } else if (a == "--shift") {
            std::string s = need(i);
            if (s == "obscura") o.shift = Shift::Obscura;
            else if (s == "reference") o.shift = Shift::Reference;
            else die("--shift: obscura or reference");
        } else if (a == "--seed") {
            o.seed = std::stoull(need(i), nullptr, 0);
            o.seed_given = true;
        } else if (a == "--repeats") o.repeats = std::max(1, std::stoi(need(i)));
        else if (a == "--pregenerate") o.pregenerate = true;
        else if (a == "--raw") o.raw = need(i);
        else if (a == "--chunk") o.chunk = std::max<size_t>(1, std::stoul(need(i)));
        else if (a == "--embree-config") o.embree_config = need(i);
        else if (!a.empty() && a[0] == '-') die("unknown option " + a + "\n" + usage);
        else if (o.mesh.empty()) o.mesh = a;
        else die("one mesh only");
    }
    if (o.mesh.empty()) die(std::string("no mesh given\n") + usage);
    if (o.rays == 0) die("--rays must be at least 1");
    if (o.threads == 0) o.threads = 1;
    if (!o.seed_given) o.seed = o.shift == Shift::Obscura ? 0x006f627363757261ull : 12345;
    return o;
}

// Traces receivers [k0, k1) with `dirs` per receiver (generated here unless pregenerated) and
// writes their values. Returns nothing; values go to out[vertex].
// One occlusion ray from `org` along `dir` (3 floats), tnear 0, up to `tfar`: the fields
// rtcOccluded1 and rtcOccluded1M read.
inline void set_ray(RTCRay& ray, const float* org, const float* dir, float tfar, uint32_t id) {
    ray.org_x = org[0], ray.org_y = org[1], ray.org_z = org[2];
    ray.tnear = 0.0f;
    ray.dir_x = dir[0], ray.dir_y = dir[1], ray.dir_z = dir[2];
    ray.time = 0.0f;
    ray.tfar = tfar;
    ray.mask = 0xFFFFFFFFu;
    ray.id = id;
    ray.flags = 0;
}

struct Tracer {
    RTCScene scene;
    const Receivers& r;
    const Directions& gen;
    const Options& o;
    const std::vector<float>* pre;  // pregenerated directions (3 N per receiver) or null

    void range(size_t k0, size_t k1, std::vector<float>& scratch, std::vector<RTCRay>& rays,
               std::vector<float>& out) const {
        const uint32_t N = o.rays;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = o.coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
        alignas(64) RTCRay16 packet;
        alignas(64) int valid[16];
        for (size_t k = k0; k < k1; k++) {
            const float* dir;
            if (pre) dir = pre->data() + 3 * static_cast<size_t>(N) * k;
            else {
                gen.of(r, k, scratch.data());
                dir = scratch.data();
            }
            const float* org = &r.org[3 * k];
            uint32_t hits = 0;
            switch (o.query) {
            case Query::One:
                for (uint32_t i = 0; i < N; i++) {
                    RTCRay ray;
                    set_ray(ray, org, &dir[3 * i], r.tfar, i);
                    rtcOccluded1(scene, &ctx, &ray);
                    hits += ray.tfar < 0.0f;  // -inf when occluded
                }
                break;
            case Query::Stream:
                for (uint32_t i = 0; i < N; i++) set_ray(rays[i], org, &dir[3 * i], r.tfar, i);
                rtcOccluded1M(scene, &ctx, rays.data(), N, sizeof(RTCRay));
                for (uint32_t i = 0; i < N; i++) hits += rays[i].tfar < 0.0f;
                break;
            case Query::Packet16:
                for (uint32_t i0 = 0; i0 < N; i0 += 16) {
                    uint32_t m = std::min<uint32_t>(16, N - i0);
                    for (uint32_t j = 0; j < 16; j++) {
                        uint32_t i = i0 + std::min(j, m - 1);
                        valid[j] = j < m ? -1 : 0;
                        packet.org_x[j] = org[0], packet.org_y[j] = org[1], packet.org_z[j] = org[2];
                        packet.tnear[j] = 0.0f;
                        packet.dir_x[j] = dir[3 * i], packet.dir_y[j] = dir[3 * i + 1], packet.dir_z[j] = dir[3 * i + 2];
                        packet.time[j] = 0.0f;
                        packet.tfar[j] = r.tfar;
                        packet.mask[j] = 0xFFFFFFFFu;
                        packet.id[j] = i;
                        packet.flags[j] = 0;
                    }
                    rtcOccluded16(valid, scene, &ctx, &packet);
                    for (uint32_t j = 0; j < m; j++) hits += packet.tfar[j] < 0.0f;
                }
                break;
            }
            out[r.vertex[k]] = static_cast<float>(static_cast<double>(N - hits) / static_cast<double>(N));
        }
    }
};

std::string json_str(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        o += c;
    }
    return o + "\"";
}

std::string num(double x) {
    if (!std::isfinite(x)) return x > 0 ? "\"inf\"" : "null";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", x);
    return buf;
}

}  // namespace

int main(int argc, char** argv) {
    using clock = std::chrono::steady_clock;
    auto secs = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
    Options o = parse(argc, argv);

    auto t0 = clock::now();
    Mesh mesh = load_obj(o.mesh);
    auto t1 = clock::now();
    Receivers rec = o.shift == Shift::Obscura ? prepare_obscura(mesh, o.range_fraction, o.seed)
                                              : prepare_reference(mesh, o.range_fraction, o.seed);
    Directions gen(o.shift, o.rays);
    auto t2 = clock::now();

    // Device: Embree's own threads (the BVH build) limited to --threads as well.
    std::string config = "threads=" + std::to_string(o.threads);
    if (!o.embree_config.empty()) config += "," + o.embree_config;
    RTCDevice device = rtcNewDevice(config.c_str());
    if (!device) die("rtcNewDevice failed");
    rtcSetDeviceErrorFunction(device, on_error, nullptr);
    bool culling = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_BACKFACE_CULLING_ENABLED) != 0;
    if (culling) die("this Embree was built with backface culling: triangles would not be two-sided");

    auto t3 = clock::now();
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, o.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    size_t T = mesh.triangles();
    if (o.shift == Shift::Obscura) {
        // obscura rounds each triangle's corners itself: 3 corners per triangle.
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), 3 * T));
        std::memcpy(vb, rec.scene_tri.data(), rec.scene_tri.size() * sizeof(float));
        auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                  3 * sizeof(uint32_t), T));
        for (size_t k = 0; k < 3 * T; k++) ib[k] = static_cast<uint32_t>(k);
    } else {
        size_t V = mesh.vertices();
        auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), V));
        std::memcpy(vb, rec.scene_pos.data(), rec.scene_pos.size() * sizeof(float));
        auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                  3 * sizeof(uint32_t), T));
        std::memcpy(ib, mesh.tri.data(), mesh.tri.size() * sizeof(uint32_t));
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    auto t4 = clock::now();
    double build_s = secs(t3, t4);

    size_t R = rec.vertex.size();
    std::vector<float> pre;
    double pregen_s = 0.0;
    if (o.pregenerate) {
        auto a = clock::now();
        pre.resize(3 * static_cast<size_t>(o.rays) * R);
        for (size_t k = 0; k < R; k++) gen.of(rec, k, pre.data() + 3 * static_cast<size_t>(o.rays) * k);
        pregen_s = secs(a, clock::now());
    }
    Tracer tracer{scene, rec, gen, o, o.pregenerate ? &pre : nullptr};

    std::vector<float> out(mesh.vertices(), std::numeric_limits<float>::quiet_NaN());
    std::vector<double> times;
    for (int rep = 0; rep < o.repeats; rep++) {
        std::atomic<size_t> next{0};
        auto worker = [&]() {
            std::vector<float> scratch(3 * static_cast<size_t>(o.rays));
            std::vector<RTCRay> rays(o.query == Query::Stream ? o.rays : 0);
            for (;;) {
                size_t k0 = next.fetch_add(o.chunk);
                if (k0 >= R) break;
                tracer.range(k0, std::min(R, k0 + o.chunk), scratch, rays, out);
            }
        };
        auto a = clock::now();
        std::vector<std::thread> pool;
        for (unsigned i = 1; i < o.threads; i++) pool.emplace_back(worker);
        worker();
        for (auto& th : pool) th.join();
        times.push_back(secs(a, clock::now()));
    }
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);

    if (!o.raw.empty()) {
        std::ofstream f(o.raw, std::ios::binary);
        f.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size() * sizeof(float)));
        if (!f) die("cannot write " + o.raw);
    }

    double trace_s = *std::min_element(times.begin(), times.end());
    uint64_t traced = static_cast<uint64_t>(R) * o.rays;
    const char* qname = o.query == Query::One ? "rtcOccluded1" : o.query == Query::Stream ? "rtcOccluded1M" : "rtcOccluded16";
    std::string base = o.mesh.substr(o.mesh.find_last_of('/') == std::string::npos ? 0 : o.mesh.find_last_of('/') + 1);
    std::ostringstream js;
    js << "{\"mesh\":" << json_str(base) << ",\"vertices\":" << mesh.vertices() << ",\"triangles\":" << T
       << ",\"receivers\":" << R << ",\"rays_per_vertex\":" << o.rays << ",\"range\":" << json_str(o.range)
       << ",\"tfar\":" << num(rec.tfar) << ",\"rays_traced\":" << traced << ",\"load_s\":" << num(secs(t0, t1))
       << ",\"setup_s\":" << num(secs(t1, t2)) << ",\"build_s\":" << num(build_s) << ",\"trace_s\":" << num(trace_s)
       << ",\"trace_s_all\":[";
    for (size_t i = 0; i < times.size(); i++) js << (i ? "," : "") << num(times[i]);
    js << "],\"rays_per_s\":" << num(trace_s > 0 ? traced / trace_s : 0) << ",\"threads\":" << o.threads
       << ",\"embree\":" << json_str(RTC_VERSION_STRING) << ",\"query\":" << json_str(qname)
       << ",\"context\":" << json_str(o.coherent ? "coherent" : "incoherent")
       << ",\"scene\":" << json_str(o.robust ? "robust" : "default")
       << ",\"shift\":" << json_str(o.shift == Shift::Obscura ? "obscura" : "reference") << ",\"seed\":" << o.seed
       << ",\"ray_generation\":" << json_str(o.pregenerate ? "before the timed trace" : "inside the timed trace")
       << ",\"pregenerate_s\":" << num(pregen_s) << ",\"repeats\":" << o.repeats << "}";
    std::puts(js.str().c_str());
    return 0;
}
