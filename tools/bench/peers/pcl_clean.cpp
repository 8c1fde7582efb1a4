// Time PCL on zedi's cleaning stages.
//
// Usage: pcl_clean ROI.ply [STAGES] [--msac] [--save FILE]
//   STAGES: comma list out of read,sor,plane,cluster (default all; read is always done)
//   --save FILE: write the cloud that enters clustering (after sor/plane) as binary PLY,
//                untimed, so another peer can cluster the very same points
//
// Stages, each on the output of the one before:
//   read     pcl::io::loadPLYFile into PointCloud<PointXYZ>
//   sor      StatisticalOutlierRemoval, setMeanK(8), setStddevMulThresh(1.0)
//   plane    SACSegmentation, SACMODEL_PERPENDICULAR_PLANE, axis (0,0,1), eps angle 5 deg,
//            distance 0.2, max iterations 1000, RANSAC (MSAC with --msac);
//            then ExtractIndices (negative) removes the plane's inliers
//   cluster  EuclideanClusterExtraction, tolerance 0.17, min size 1, KdTree search
// Prints one JSON object with seconds and points in/out per stage.
#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Clock = std::chrono::steady_clock;

static double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

int main(int argc, char **argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s ROI.ply [read,sor,plane,cluster] [--msac] [--save FILE]\n", argv[0]);
    return 2;
  }
  std::string path = argv[1];
  std::string stages = "read,sor,plane,cluster";
  bool msac = false;
  std::string save;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--msac") == 0) msac = true;
    else if (std::strcmp(argv[i], "--save") == 0 && i + 1 < argc) save = argv[++i];
    else stages = argv[i];
  }
  auto want = [&](const char *s) { return ("," + stages + ",").find(std::string(",") + s + ",") != std::string::npos; };

  std::vector<std::string> recs;
  char buf[1024];

  Cloud::Ptr cloud(new Cloud);
  auto t = Clock::now();
  if (pcl::io::loadPLYFile<pcl::PointXYZ>(path, *cloud) < 0 || cloud->empty()) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    return 1;
  }
  std::snprintf(buf, sizeof buf, "{\"stage\": \"read\", \"seconds\": %.3f, \"points_out\": %zu}",
                since(t), cloud->size());
  recs.push_back(buf);

  if (want("sor")) {
    Cloud::Ptr out(new Cloud);
    t = Clock::now();
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(8);
    sor.setStddevMulThresh(1.0);
    sor.filter(*out);
    std::snprintf(buf, sizeof buf,
                  "{\"stage\": \"sor\", \"seconds\": %.3f, \"points_in\": %zu, \"points_out\": %zu}",
                  since(t), cloud->size(), out->size());
    recs.push_back(buf);
    cloud = out;
  }

  if (want("plane")) {
    Cloud::Ptr out(new Cloud);
    pcl::ModelCoefficients coeff;
    pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
    t = Clock::now();
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setMethodType(msac ? pcl::SAC_MSAC : pcl::SAC_RANSAC);
    seg.setAxis(Eigen::Vector3f(0.f, 0.f, 1.f));
    seg.setEpsAngle(5.0 * M_PI / 180.0);
    seg.setDistanceThreshold(0.2);
    seg.setMaxIterations(1000);
    seg.setInputCloud(cloud);
    seg.segment(*inliers, coeff);
    double t_seg = since(t);
    pcl::ExtractIndices<pcl::PointXYZ> ex;
    ex.setInputCloud(cloud);
    ex.setIndices(inliers);
    ex.setNegative(true);
    ex.filter(*out);
    double a = 0, b = 0, c = 0, d = 0;
    if (coeff.values.size() == 4) {
      a = coeff.values[0]; b = coeff.values[1]; c = coeff.values[2]; d = coeff.values[3];
    }
    double norm = std::sqrt(a * a + b * b + c * c);
    double tilt = norm > 0 ? std::acos(std::fabs(c) / norm) * 180.0 / M_PI : -1.0;
    std::snprintf(buf, sizeof buf,
                  "{\"stage\": \"plane\", \"seconds\": %.3f, \"segment_seconds\": %.3f, "
                  "\"method\": \"%s\", \"points_in\": %zu, \"plane_inliers\": %zu, "
                  "\"plane_model\": [%.5f, %.5f, %.5f, %.5f], \"normal_tilt_deg\": %.3f, "
                  "\"points_out\": %zu}",
                  since(t), t_seg, msac ? "MSAC" : "RANSAC", cloud->size(),
                  inliers->indices.size(), a, b, c, d, tilt, out->size());
    recs.push_back(buf);
    cloud = out;
  }

  if (!save.empty() && pcl::io::savePLYFileBinary(save, *cloud) < 0) {
    std::fprintf(stderr, "cannot write %s\n", save.c_str());
    return 1;
  }

  if (want("cluster")) {
    std::vector<pcl::PointIndices> clusters;
    t = Clock::now();
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(cloud);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.17);
    ec.setMinClusterSize(1);
    ec.setMaxClusterSize(static_cast<pcl::uindex_t>(cloud->size()));
    ec.setSearchMethod(tree);
    ec.setInputCloud(cloud);
    ec.extract(clusters);
    size_t largest = 0, total = 0;
    for (const auto &cl : clusters) {
      largest = std::max(largest, cl.indices.size());
      total += cl.indices.size();
    }
    std::snprintf(buf, sizeof buf,
                  "{\"stage\": \"cluster\", \"seconds\": %.3f, \"points_in\": %zu, "
                  "\"clusters\": %zu, \"largest_cluster\": %zu, \"points_out\": %zu}",
                  since(t), cloud->size(), clusters.size(), largest, total);
    recs.push_back(buf);
  }

  std::printf("{\n \"peer\": \"pcl\",\n \"version\": \"%s\",\n \"input\": \"%s\",\n \"stages\": [\n",
              PCL_VERSION_PRETTY, path.c_str());
  for (size_t i = 0; i < recs.size(); ++i)
    std::printf("  %s%s\n", recs[i].c_str(), i + 1 < recs.size() ? "," : "");
  std::printf(" ]\n}\n");
  return 0;
}
