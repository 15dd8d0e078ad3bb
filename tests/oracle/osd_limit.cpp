// The tests' OpenSubdiv oracle: uniform refinement and Far::PrimvarRefiner::Limit.
//
// Test-only: the add-on is numpy and never links this.  tests/oracle/opensubdiv.py
// compiles it on demand (g++, Debian's libosd-dev: bash tools/setup_oracle.sh) and
// talks to it through stdin and stdout, in text:
//
//   in:  scheme(0 Catmull-Clark, 1 Loop) boundary(0 edges only, 1 edges and corners)
//        levels n_verts n_faces
//        n_verts lines "x y z"; one line of n_faces face sizes; one line of corners
//        n_creases, then lines "a b sharpness"; n_corners, then lines "v sharpness"
//   out: n_verts of the finest level, then per vertex one line of 12 numbers:
//        the refined position, the limit position, the two limit tangents
//
// Positions and tangents are computed in double precision (PrimvarRefinerReal<double>).

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>

#include <cstdio>
#include <iostream>
#include <vector>

using namespace OpenSubdiv;

struct Point {
    double x[3];
    void Clear() { x[0] = x[1] = x[2] = 0.0; }
    void AddWithWeight(Point const &p, double w) {
        x[0] += w * p.x[0];
        x[1] += w * p.x[1];
        x[2] += w * p.x[2];
    }
};

int main() {
    int scheme, boundary, levels, nv, nf;
    if (!(std::cin >> scheme >> boundary >> levels >> nv >> nf)) return 2;
    std::vector<Point> coarse(nv);
    for (auto &p : coarse) std::cin >> p.x[0] >> p.x[1] >> p.x[2];
    std::vector<int> sizes(nf);
    int nc = 0;
    for (auto &s : sizes) { std::cin >> s; nc += s; }
    std::vector<int> corners(nc);
    for (auto &c : corners) std::cin >> c;
    int ncr;
    std::cin >> ncr;
    std::vector<int> pairs(2 * ncr);
    std::vector<float> sharp(ncr);
    for (int i = 0; i < ncr; ++i) std::cin >> pairs[2 * i] >> pairs[2 * i + 1] >> sharp[i];
    int nco;
    std::cin >> nco;
    std::vector<int> cverts(nco);
    std::vector<float> csharp(nco);
    for (int i = 0; i < nco; ++i) std::cin >> cverts[i] >> csharp[i];
    if (!std::cin) return 2;

    Sdc::Options options;
    options.SetVtxBoundaryInterpolation(boundary ? Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER
                                                 : Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
    Far::TopologyDescriptor desc;
    desc.numVertices = nv;
    desc.numFaces = nf;
    desc.numVertsPerFace = sizes.data();
    desc.vertIndicesPerFace = corners.data();
    desc.numCreases = ncr;
    desc.creaseVertexIndexPairs = pairs.data();
    desc.creaseWeights = sharp.data();
    desc.numCorners = nco;
    desc.cornerVertexIndices = cverts.data();
    desc.cornerWeights = csharp.data();

    typedef Far::TopologyRefinerFactory<Far::TopologyDescriptor> Factory;
    Far::TopologyRefiner *refiner = Factory::Create(
        desc, Factory::Options(scheme ? Sdc::SCHEME_LOOP : Sdc::SCHEME_CATMARK, options));
    if (!refiner) return 3;
    Far::TopologyRefiner::UniformOptions uniform(levels);
    uniform.fullTopologyInLastLevel = true;  // Limit() needs the last level's rings
    refiner->RefineUniform(uniform);

    std::vector<Point> buffer(refiner->GetNumVerticesTotal());
    std::copy(coarse.begin(), coarse.end(), buffer.begin());
    Point *src = buffer.data();
    Far::PrimvarRefinerReal<double> primvar(*refiner);
    for (int level = 1; level <= levels; ++level) {
        Point *dst = src + refiner->GetLevel(level - 1).GetNumVertices();
        primvar.Interpolate(level, src, dst);
        src = dst;
    }
    int nfine = refiner->GetLevel(levels).GetNumVertices();
    std::vector<Point> limit(nfine), tan1(nfine), tan2(nfine);
    primvar.Limit(src, limit, tan1, tan2);

    std::printf("%d\n", nfine);
    for (int i = 0; i < nfine; ++i) {
        Point const *row[4] = {&src[i], &limit[i], &tan1[i], &tan2[i]};
        for (int k = 0; k < 4; ++k)
            std::printf("%.17g %.17g %.17g ", row[k]->x[0], row[k]->x[1], row[k]->x[2]);
        std::printf("\n");
    }
    delete refiner;
    return 0;
}
