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
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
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
// regular and end-cap patches around what remains irregular. Those patches approximate the
// exact limit near irregular features, by an amount that shrinks with the quality, so matching
// Blender means evaluating the same patches at the same parameters. The parameters of every
// refined vertex come from a uniform patch table of the uniformly refined cage.
void evaluate_like_blender(const Far::TopologyDescriptor &desc, const Sdc::Options &sdc,
                           const Far::TopologyRefiner &uniform_refiner, int level, int quality,
                           std::vector<Vec3> &pos, std::vector<Vec3> &du, std::vector<Vec3> &dv,
                           const float *cage_positions)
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
    if (patches->GetNumLocalPoints() > 0)
        patches->GetLocalPointStencilTable()->UpdateValues(cvs.data(), cvs.data() + nrefined);

    // Parameters of the uniformly refined vertices, from a uniform table of the final level.
    Far::PatchTableFactory::Options uopt;
    uopt.includeBaseLevelIndices = false;
    std::unique_ptr<Far::PatchTable> grid(Far::PatchTableFactory::Create(uniform_refiner, uopt));
    if (!grid)
        throw std::runtime_error("OpenSubdiv could not build the uniform patch table");
    Far::PatchMap map(*patches);
    const int nfine = uniform_refiner.GetLevel(level).GetNumVertices();
    std::vector<char> done(nfine, 0);
    static const double corner_st[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    float wp[20], wu[20], wv[20];
    for (int a = 0; a < grid->GetNumPatchArrays(); a++)
        for (int pi = 0; pi < grid->GetNumPatches(a); pi++) {
            Far::ConstIndexArray pv = grid->GetPatchVertices(a, pi);
            Far::PatchParam param = grid->GetPatchParam(a, pi);
            for (int k = 0; k < pv.size() && k < 4; k++) {
                int v = pv[k];
                if (v < 0 || v >= nfine || done[v])
                    continue;
                double u = corner_st[k][0], t = corner_st[k][1];
                param.Unnormalize(u, t);
                const Far::PatchTable::PatchHandle *h = map.FindPatch(param.GetFaceId(), u, t);
                if (!h)
                    throw std::runtime_error("no patch covers a refined vertex");
                patches->EvaluateBasis(*h, static_cast<float>(u), static_cast<float>(t), wp, wu,
                                       wv);
                Far::ConstIndexArray cv = patches->GetPatchVertices(*h);
                Vec3 P{}, U{}, V{};
                for (int c = 0; c < cv.size(); c++) {
                    P.AddWithWeight(cvs[cv[c]], wp[c]);
                    U.AddWithWeight(cvs[cv[c]], wu[c]);
                    V.AddWithWeight(cvs[cv[c]], wv[c]);
                }
                pos[v] = P;
                du[v] = U;
                dv[v] = V;
                done[v] = 1;
            }
        }
    for (int v = 0; v < nfine; v++)
        if (!done[v])
            throw std::runtime_error("a refined vertex has no parameters");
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
    uniform.fullTopologyInLastLevel = true;
    refiner->RefineUniform(uniform);

    // Positions, level by level.
    std::vector<Vec3> verts(refiner->GetNumVerticesTotal());
    for (uint32_t v = 0; v < in->vertex_count; v++)
        for (int k = 0; k < 3; k++)
            verts[v].p[k] = in->positions[3 * v + k];
    Far::PrimvarRefiner primvar(*refiner);
    Vec3 *src = verts.data();
    for (int l = 1; l <= level; l++) {
        Vec3 *dst = src + refiner->GetLevel(l - 1).GetNumVertices();
        primvar.Interpolate(l, src, dst);
        src = dst;
    }
    const Far::TopologyLevel &fine = refiner->GetLevel(level);
    const int nverts = fine.GetNumVertices(), nfaces = fine.GetNumFaces();
    std::vector<Vec3> final_pos(src, src + nverts), du(nverts), dv(nverts);
    bool have_tangents = false;
    if (in->limit) {
        evaluate_like_blender(desc, sdc, *refiner, level, in->quality, final_pos, du, dv,
                              in->positions);
        have_tangents = true;
    }

    // UVs on the same path.
    std::vector<Vec2> fine_uv;
    if (in->face_uvs) {
        std::vector<Vec2> fv(refiner->GetNumFVarValuesTotal(0));
        std::copy(uv_values.begin(), uv_values.end(), fv.begin());
        Vec2 *usrc = fv.data();
        for (int l = 1; l <= level; l++) {
            Vec2 *udst = usrc + refiner->GetLevel(l - 1).GetNumFVarValues(0);
            primvar.InterpolateFaceVarying(l, usrc, udst, 0);
            usrc = udst;
        }
        fine_uv.assign(usrc, usrc + fine.GetNumFVarValues(0));
        if (in->limit) {
            std::vector<Vec2> lim(fine_uv.size());
            primvar.LimitFaceVarying(usrc, lim, 0);
            fine_uv.swap(lim);
        }
    }

    // Output: two triangles per refined quad, with the cage face each comes from.
    size_t ntri = 2 * static_cast<size_t>(nfaces);
    out->vertex_count = static_cast<uint32_t>(nverts);
    out->triangle_count = static_cast<uint32_t>(ntri);
    out->positions = alloc<float>(3 * static_cast<size_t>(nverts));
    out->triangles = alloc<uint32_t>(3 * ntri);
    out->corner_normals = alloc<float>(9 * ntri);
    out->triangle_face = alloc<uint32_t>(ntri);
    out->corner_uvs = in->face_uvs ? alloc<float>(6 * ntri) : nullptr;
    for (int v = 0; v < nverts; v++)
        for (int k = 0; k < 3; k++)
            out->positions[3 * v + k] = static_cast<float>(final_pos[v].p[k]);
    size_t t = 0;
    for (int f = 0; f < nfaces; f++) {
        Far::ConstIndexArray fvx = fine.GetFaceVertices(f);
        if (fvx.size() != 4)
            throw std::runtime_error("refined face is not a quad");
        int base = f;
        for (int l = level; l >= 1; l--)
            base = refiner->GetLevel(l).GetFaceParentFace(base);
        Far::ConstIndexArray fuv;
        if (in->face_uvs)
            fuv = fine.GetFaceFVarValues(f, 0);
        static const int split[2][3] = {{0, 1, 2}, {0, 2, 3}};
        for (const auto &tri : split) {
            // The triangle's own normal decides which way the limit normals face.
            double g[3];
            {
                const Vec3 &a = final_pos[fvx[tri[0]]], &b = final_pos[fvx[tri[1]]],
                           &c = final_pos[fvx[tri[2]]];
                Vec3 e1{{b.p[0] - a.p[0], b.p[1] - a.p[1], b.p[2] - a.p[2]}};
                Vec3 e2{{c.p[0] - a.p[0], c.p[1] - a.p[1], c.p[2] - a.p[2]}};
                normal_of(e1, e2, g);
            }
            for (int k = 0; k < 3; k++) {
                int v = fvx[tri[k]];
                out->triangles[3 * t + k] = static_cast<uint32_t>(v);
                double n[3] = {g[0], g[1], g[2]};
                if (have_tangents) {
                    normal_of(du[v], dv[v], n);
                    double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
                    if (!(len > 0.0) || !std::isfinite(len)) {
                        n[0] = g[0];
                        n[1] = g[1];
                        n[2] = g[2];
                    } else if (n[0] * g[0] + n[1] * g[1] + n[2] * g[2] < 0.0) {
                        n[0] = -n[0];
                        n[1] = -n[1];
                        n[2] = -n[2];
                    }
                }
                double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
                for (int j = 0; j < 3; j++)
                    out->corner_normals[9 * t + 3 * k + j] =
                        len > 0.0 ? static_cast<float>(n[j] / len) : 0.0f;
                if (out->corner_uvs) {
                    const Vec2 &uv = fine_uv[fuv[tri[k]]];
                    out->corner_uvs[6 * t + 2 * k] = static_cast<float>(uv.p[0]);
                    out->corner_uvs[6 * t + 2 * k + 1] = static_cast<float>(uv.p[1]);
                }
            }
            out->triangle_face[t] = static_cast<uint32_t>(base);
            t++;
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
    std::free(out->corner_normals);
    std::free(out->corner_uvs);
    std::free(out->triangle_face);
    std::memset(out, 0, sizeof *out);
}
