// Catmull-Clark refinement with OpenSubdiv Far, behind the C interface of subdiv.h.
//
// The cage is refined uniformly to the requested level (the topology Blender's Subdivision
// Surface modifier produces), positions are interpolated level by level and, when asked, moved
// to the limit surface with the limit masks, which also give the tangents for the normals. At
// levels up to the modifier's quality, limit points coincide with the corners of the patches
// Blender evaluates, so the vertices agree with Blender's evaluated mesh. No exception leaves
// this file.
#include "subdiv.h"

#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <vector>

namespace {

using namespace OpenSubdiv;

// Primvar types with the interface Far's PrimvarRefiner expects.
struct Vec3 {
    double p[3];
    void Clear(void * = nullptr) { p[0] = p[1] = p[2] = 0.0; }
    void AddWithWeight(Vec3 const &s, float w)
    {
        p[0] += w * s.p[0];
        p[1] += w * s.p[1];
        p[2] += w * s.p[2];
    }
};

struct Vec2 {
    double p[2];
    void Clear(void * = nullptr) { p[0] = p[1] = 0.0; }
    void AddWithWeight(Vec2 const &s, float w)
    {
        p[0] += w * s.p[0];
        p[1] += w * s.p[1];
    }
};

void message(char *err, size_t size, const char *text)
{
    if (err && size)
        std::snprintf(err, size, "%s", text);
}

template <typename T> T *alloc(size_t n)
{
    T *p = static_cast<T *>(std::malloc(n * sizeof(T) + 1));
    if (!p)
        throw std::bad_alloc();
    return p;
}

// UV values equal at the same cage vertex are one face-varying value, as Blender merges them;
// otherwise every cage edge would be a UV seam.
void weld_uvs(const rel_subdiv_input *in, std::vector<Vec2> &values, std::vector<int> &indices)
{
    std::map<std::tuple<uint32_t, float, float>, int> seen;
    size_t corners = indices.size();
    for (size_t i = 0; i < corners; i++) {
        float u = in->face_uvs[2 * i], v = in->face_uvs[2 * i + 1];
        auto key = std::make_tuple(in->face_vertices[i], u, v);
        auto it = seen.find(key);
        if (it == seen.end()) {
            it = seen.emplace(key, static_cast<int>(values.size())).first;
            values.push_back(Vec2{{u, v}});
        }
        indices[i] = it->second;
    }
}

void normal_of(const Vec3 &du, const Vec3 &dv, double n[3])
{
    n[0] = du.p[1] * dv.p[2] - du.p[2] * dv.p[1];
    n[1] = du.p[2] * dv.p[0] - du.p[0] * dv.p[2];
    n[2] = du.p[0] * dv.p[1] - du.p[1] * dv.p[0];
}

// Blender evaluates the limit surface with OpenSubdiv's patches: the cage refined adaptively
// to the modifier's quality (isolation level), regular B-spline patches where the surface is
// regular and end-cap patches around what remains irregular, infinitely sharp features on
// patches of their own. Those patches approximate the exact limit near irregular features, by an
// amount that shrinks with the quality, so matching Blender means evaluating the same patches at
// the same parameters. The parameters of every refined vertex come from a uniform patch table of
// the uniformly refined cage. Writes positions and (unoriented) limit normals.
void evaluate_like_blender(const Far::TopologyDescriptor &desc, const Sdc::Options &sdc,
                           const Far::TopologyRefiner &uniform_refiner, int level, int quality,
                           const float *cage_positions, float *positions, float *normals)
{
    using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
    std::unique_ptr<Far::TopologyRefiner> adaptive(
        Factory::Create(desc, Factory::Options(Sdc::SCHEME_CATMARK, sdc)));
    if (!adaptive)
        throw std::runtime_error("OpenSubdiv rejected the cage topology");
    Far::PatchTableFactory::Options popt(quality);
    popt.SetEndCapType(Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS);
    // Infinitely sharp creases and corners get their own patches rather than being isolated to
    // the quality level; without this, creased cages differ from Blender's by up to 1e-2.
    popt.useInfSharpPatch = true;
    // Single-precision stencils and bases (the default, said here because the stencil table is
    // read below with the same precision).
    popt.SetPatchPrecision<float>();
    adaptive->RefineAdaptive(popt.GetRefineAdaptiveOptions());
    std::unique_ptr<Far::PatchTable> patches(Far::PatchTableFactory::Create(*adaptive, popt));
    if (!patches)
        throw std::runtime_error("OpenSubdiv could not build the patch table");

    // Control points: every refined vertex of the adaptive refiner, then the end caps' local
    // points computed from them.
    const int nrefined = adaptive->GetNumVerticesTotal();
    std::vector<Vec3> cvs(nrefined + patches->GetNumLocalPoints());
    const int nbase = adaptive->GetLevel(0).GetNumVertices();
    for (int v = 0; v < nbase; v++)
        for (int k = 0; k < 3; k++)
            cvs[v].p[k] = cage_positions[3 * v + k];
    Far::PrimvarRefiner primvar(*adaptive);
    Vec3 *src = cvs.data();
    for (int l = 1; l <= adaptive->GetMaxLevel(); l++) {
        Vec3 *dst = src + adaptive->GetLevel(l - 1).GetNumVertices();
        primvar.Interpolate(l, src, dst);
        src = dst;
    }
    // The typed accessor: the untyped GetLocalPointStencilTable() static_casts the table, a
    // StencilTableReal<float>, down to StencilTable, which it is not (UBSan's bad downcast).
    if (patches->GetNumLocalPoints() > 0) {
        const Far::StencilTableReal<float> *local =
            patches->LocalPointStencilPrecisionMatchesType<float>()
                ? patches->GetLocalPointStencilTable<float>()
                : nullptr;
        if (!local)
            throw std::runtime_error("OpenSubdiv built no single-precision end-cap stencils");
        local->UpdateValues(cvs.data(), cvs.data() + nrefined);
    }

    // Each refined vertex takes its parameters from the first uniform patch that has it as a
    // corner, which makes the result independent of the thread count.
    Far::PatchTableFactory::Options uopt;
    uopt.includeBaseLevelIndices = false;
    std::unique_ptr<Far::PatchTable> grid(Far::PatchTableFactory::Create(uniform_refiner, uopt));
    if (!grid)
        throw std::runtime_error("OpenSubdiv could not build the uniform patch table");
    const int nfine = uniform_refiner.GetLevel(level).GetNumVertices();
    struct Where {
        int face;
        double u, v;
    };
    std::vector<Where> where(nfine, Where{-1, 0.0, 0.0});
    static const double corner_st[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int a = 0; a < grid->GetNumPatchArrays(); a++)
        for (int pi = 0; pi < grid->GetNumPatches(a); pi++) {
            Far::ConstIndexArray pv = grid->GetPatchVertices(a, pi);
            Far::PatchParam param = grid->GetPatchParam(a, pi);
            for (int k = 0; k < pv.size() && k < 4; k++) {
                int v = pv[k];
                if (v < 0 || v >= nfine || where[v].face >= 0)
                    continue;
                double u = corner_st[k][0], t = corner_st[k][1];
                param.Unnormalize(u, t);
                where[v] = Where{param.GetFaceId(), u, t};
            }
        }

    Far::PatchMap map(*patches);
    std::atomic<int> failed(0);
    auto work = [&](int begin, int end) {
        try {
            float wp[20], wu[20], wv[20];
            for (int v = begin; v < end; v++) {
                const Where &w = where[v];
                const Far::PatchTable::PatchHandle *h =
                    w.face >= 0 ? map.FindPatch(w.face, w.u, w.v) : nullptr;
                if (!h) {
                    failed = 1;
                    return;
                }
                patches->EvaluateBasis(*h, static_cast<float>(w.u), static_cast<float>(w.v), wp,
                                       wu, wv);
                Far::ConstIndexArray cv = patches->GetPatchVertices(*h);
                Vec3 P{}, U{}, V{};
                for (int c = 0; c < cv.size(); c++) {
                    P.AddWithWeight(cvs[cv[c]], wp[c]);
                    U.AddWithWeight(cvs[cv[c]], wu[c]);
                    V.AddWithWeight(cvs[cv[c]], wv[c]);
                }
                double n[3];
                normal_of(U, V, n);
                for (int k = 0; k < 3; k++) {
                    positions[3 * v + k] = static_cast<float>(P.p[k]);
                    normals[3 * v + k] = static_cast<float>(n[k]);
                }
            }
        } catch (...) {
            failed = 1;
        }
    };
    // The vertices are independent: split them over the cores.
    unsigned threads = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
    if (nfine < 4096)
        threads = 1;
    std::vector<std::thread> pool;
    int chunk = (nfine + static_cast<int>(threads) - 1) / static_cast<int>(threads);
    for (unsigned i = 1; i < threads; i++) {
        int b = static_cast<int>(i) * chunk, e = std::min(nfine, b + chunk);
        if (b < e)
            pool.emplace_back(work, b, e);
    }
    work(0, std::min(nfine, chunk));
    for (auto &t : pool)
        t.join();
    if (failed)
        throw std::runtime_error("a refined vertex could not be evaluated on the limit surface");
}

int refine(const rel_subdiv_input *in, rel_subdiv_output *out, char *err, size_t err_size)
{
    if (in->level < 1 || in->level > 8) {
        message(err, err_size, "subdivision level must be in 1..8");
        return -1;
    }
    if (in->uv_interpolation < 0 || in->uv_interpolation > 5) {
        message(err, err_size, "unknown UV interpolation");
        return -1;
    }
    size_t corners = 0;
    for (uint32_t f = 0; f < in->face_count; f++) {
        if (in->face_sizes[f] < 3) {
            message(err, err_size, "a face has fewer than 3 vertices");
            return -1;
        }
        corners += in->face_sizes[f];
    }
    for (size_t i = 0; i < corners; i++)
        if (in->face_vertices[i] >= in->vertex_count) {
            message(err, err_size, "a face uses a vertex index out of range");
            return -1;
        }
    for (uint32_t i = 0; i < 2 * in->crease_count; i++)
        if (in->crease_edges[i] >= in->vertex_count) {
            message(err, err_size, "a crease uses a vertex index out of range");
            return -1;
        }

    std::vector<int> sizes(in->face_sizes, in->face_sizes + in->face_count);
    std::vector<int> fverts(in->face_vertices, in->face_vertices + corners);
    std::vector<int> crease_pairs(in->crease_edges, in->crease_edges + 2 * in->crease_count);
    std::vector<int> corner_vertices;
    std::vector<float> corner_weights;
    if (in->vertex_sharpness)
        for (uint32_t v = 0; v < in->vertex_count; v++)
            if (in->vertex_sharpness[v] > 0.0f) {
                corner_vertices.push_back(static_cast<int>(v));
                corner_weights.push_back(in->vertex_sharpness[v]);
            }
    std::vector<Vec2> uv_values;
    std::vector<int> uv_indices(corners);
    if (in->face_uvs)
        weld_uvs(in, uv_values, uv_indices);

    Far::TopologyDescriptor desc;
    desc.numVertices = static_cast<int>(in->vertex_count);
    desc.numFaces = static_cast<int>(in->face_count);
    desc.numVertsPerFace = sizes.data();
    desc.vertIndicesPerFace = fverts.data();
    desc.numCreases = static_cast<int>(in->crease_count);
    desc.creaseVertexIndexPairs = crease_pairs.data();
    desc.creaseWeights = in->crease_sharpness;
    desc.numCorners = static_cast<int>(corner_vertices.size());
    desc.cornerVertexIndices = corner_vertices.data();
    desc.cornerWeights = corner_weights.data();
    Far::TopologyDescriptor::FVarChannel channel;
    if (in->face_uvs) {
        channel.numValues = static_cast<int>(uv_values.size());
        channel.valueIndices = uv_indices.data();
        desc.numFVarChannels = 1;
        desc.fvarChannels = &channel;
    }

    Sdc::Options sdc;
    sdc.SetVtxBoundaryInterpolation(in->boundary_corners ? Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER
                                                         : Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
    sdc.SetFVarLinearInterpolation(
        static_cast<Sdc::Options::FVarLinearInterpolation>(in->uv_interpolation));
    using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
    std::unique_ptr<Far::TopologyRefiner> refiner(
        Factory::Create(desc, Factory::Options(Sdc::SCHEME_CATMARK, sdc)));
    if (!refiner) {
        message(err, err_size, "OpenSubdiv rejected the cage topology");
        return -1;
    }
    const int level = static_cast<int>(in->level);
    Far::TopologyRefiner::UniformOptions uniform(level);
    // The last level's full topology (edges, vertex relations) costs memory and time and is not
    // needed: faces, their parents and their face-varying values are kept regardless.
    uniform.fullTopologyInLastLevel = false;
    refiner->RefineUniform(uniform);
    const Far::TopologyLevel &fine = refiner->GetLevel(level);
    const int nverts = fine.GetNumVertices(), nfaces = fine.GetNumFaces();
    const size_t ntri = 2 * static_cast<size_t>(nfaces);
    out->vertex_count = static_cast<uint32_t>(nverts);
    out->triangle_count = static_cast<uint32_t>(ntri);
    out->positions = alloc<float>(3 * static_cast<size_t>(nverts));
    out->vertex_normals = alloc<float>(3 * static_cast<size_t>(nverts));
    out->triangles = alloc<uint32_t>(3 * ntri);
    out->triangle_face = alloc<uint32_t>(ntri);
    out->corner_uvs = in->face_uvs ? alloc<float>(6 * ntri) : nullptr;

    Far::PrimvarRefiner primvar(*refiner);
    bool oriented_normals = false;
    if (in->limit) {
        evaluate_like_blender(desc, sdc, *refiner, level, in->quality, in->positions,
                              out->positions, out->vertex_normals);
    } else {
        // Without the limit, Blender keeps the refined control points: interpolate level by
        // level, and take area-weighted averages of the faces' normals.
        std::vector<Vec3> verts(refiner->GetNumVerticesTotal());
        for (uint32_t v = 0; v < in->vertex_count; v++)
            for (int k = 0; k < 3; k++)
                verts[v].p[k] = in->positions[3 * v + k];
        Vec3 *src = verts.data();
        for (int l = 1; l <= level; l++) {
            Vec3 *dst = src + refiner->GetLevel(l - 1).GetNumVertices();
            primvar.Interpolate(l, src, dst);
            src = dst;
        }
        std::vector<double> acc(3 * static_cast<size_t>(nverts), 0.0);
        for (int f = 0; f < nfaces; f++) {
            Far::ConstIndexArray q = fine.GetFaceVertices(f);
            const Vec3 &a = src[q[0]], &b = src[q[1]], &c = src[q[2]], &d = src[q[3]];
            Vec3 d1{{c.p[0] - a.p[0], c.p[1] - a.p[1], c.p[2] - a.p[2]}};
            Vec3 d2{{d.p[0] - b.p[0], d.p[1] - b.p[1], d.p[2] - b.p[2]}};
            double n[3];
            normal_of(d1, d2, n);
            for (int k = 0; k < 4; k++)
                for (int j = 0; j < 3; j++)
                    acc[3 * q[k] + j] += n[j];
        }
        for (int v = 0; v < nverts; v++)
            for (int k = 0; k < 3; k++) {
                out->positions[3 * v + k] = static_cast<float>(src[v].p[k]);
                out->vertex_normals[3 * v + k] = static_cast<float>(acc[3 * v + k]);
            }
        oriented_normals = true;
    }

    // Triangles, the cage face of each, and the normals' orientation: a limit normal faces the
    // way of the first refined face around its vertex.
    std::vector<char> oriented(oriented_normals ? 0 : nverts, 0);
    std::vector<int> corner_fvar(in->face_uvs ? 3 * ntri : 0);
    const float *P = out->positions;
    float *N = out->vertex_normals;
    size_t t = 0;
    for (int f = 0; f < nfaces; f++) {
        Far::ConstIndexArray q = fine.GetFaceVertices(f);
        if (q.size() != 4)
            throw std::runtime_error("refined face is not a quad");
        int base = f;
        for (int l = level; l >= 1; l--)
            base = refiner->GetLevel(l).GetFaceParentFace(base);
        if (!oriented_normals) {
            Vec3 d1{{(double)P[3 * q[2]] - P[3 * q[0]], (double)P[3 * q[2] + 1] - P[3 * q[0] + 1],
                     (double)P[3 * q[2] + 2] - P[3 * q[0] + 2]}};
            Vec3 d2{{(double)P[3 * q[3]] - P[3 * q[1]], (double)P[3 * q[3] + 1] - P[3 * q[1] + 1],
                     (double)P[3 * q[3] + 2] - P[3 * q[1] + 2]}};
            double g[3];
            normal_of(d1, d2, g);
            for (int k = 0; k < 4; k++) {
                int v = q[k];
                if (oriented[v])
                    continue;
                oriented[v] = 1;
                if (N[3 * v] * g[0] + N[3 * v + 1] * g[1] + N[3 * v + 2] * g[2] < 0.0)
                    for (int j = 0; j < 3; j++)
                        N[3 * v + j] = -N[3 * v + j];
            }
        }
        static const int split[2][3] = {{0, 1, 2}, {0, 2, 3}};
        Far::ConstIndexArray fuv;
        if (in->face_uvs)
            fuv = fine.GetFaceFVarValues(f, 0);
        for (const auto &tri : split) {
            for (int k = 0; k < 3; k++)
                out->triangles[3 * t + k] = static_cast<uint32_t>(q[tri[k]]);
            out->triangle_face[t] = static_cast<uint32_t>(base);
            if (in->face_uvs)
                for (int k = 0; k < 3; k++)
                    corner_fvar[3 * t + k] = fuv[tri[k]];
            t++;
        }
    }
    // Unit normals (a zero one, at a degenerate point, stays zero: the renderer then uses the
    // triangle's own normal).
    for (int v = 0; v < nverts; v++) {
        double len = std::sqrt((double)N[3 * v] * N[3 * v] + (double)N[3 * v + 1] * N[3 * v + 1] +
                               (double)N[3 * v + 2] * N[3 * v + 2]);
        for (int k = 0; k < 3; k++)
            N[3 * v + k] = len > 0.0 && std::isfinite(len) ? static_cast<float>(N[3 * v + k] / len)
                                                           : 0.0f;
    }

    // UVs: the face-varying values refined level by level with the modifier's UV rule. They are
    // not projected to the limit surface: at levels up to the quality, the linear face-varying
    // patches of the isolated faces take exactly these values at their corners.
    if (in->face_uvs) {
        std::vector<Vec2> fv(refiner->GetNumFVarValuesTotal(0));
        std::copy(uv_values.begin(), uv_values.end(), fv.begin());
        Vec2 *usrc = fv.data();
        for (int l = 1; l <= level; l++) {
            Vec2 *udst = usrc + refiner->GetLevel(l - 1).GetNumFVarValues(0);
            primvar.InterpolateFaceVarying(l, usrc, udst, 0);
            usrc = udst;
        }
        const Vec2 *fine_uv = usrc;
        for (size_t c = 0; c < 3 * ntri; c++) {
            const Vec2 &uv = fine_uv[static_cast<size_t>(corner_fvar[c])];
            out->corner_uvs[2 * c] = static_cast<float>(uv.p[0]);
            out->corner_uvs[2 * c + 1] = static_cast<float>(uv.p[1]);
        }
    }
    return 0;
}

} // namespace

extern "C" int rel_subdiv_refine(const rel_subdiv_input *in, rel_subdiv_output *out, char *err,
                                 size_t err_size)
{
    std::memset(out, 0, sizeof *out);
    try {
        int r = refine(in, out, err, err_size);
        if (r != 0)
            rel_subdiv_output_free(out);
        return r;
    } catch (const std::bad_alloc &) {
        rel_subdiv_output_free(out);
        message(err, err_size, "out of memory during subdivision");
    } catch (const std::exception &e) {
        rel_subdiv_output_free(out);
        if (err && err_size)
            std::snprintf(err, err_size, "subdivision failed: %s", e.what());
    } catch (...) {
        rel_subdiv_output_free(out);
        message(err, err_size, "subdivision failed");
    }
    return -1;
}

extern "C" void rel_subdiv_output_free(rel_subdiv_output *out)
{
    std::free(out->positions);
    std::free(out->triangles);
    std::free(out->vertex_normals);
    std::free(out->corner_uvs);
    std::free(out->triangle_face);
    std::memset(out, 0, sizeof *out);
}
