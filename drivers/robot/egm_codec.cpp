// ABB EGM path correction (robot_codec.hpp): one reused EgmRobot, one reused EgmSensorPathCorr.
#include <cmath>

#include "egm.pb.h"
#include "seamstream/drivers/robot_codec.hpp"

namespace seamstream::drivers {

namespace {

// Every message of the tree allocated once and its unknown-field string given the room of a whole
// datagram: a reused lite message clears that string but keeps its capacity, so parsing never
// allocates again (a garbage datagram's unknown fields land there too).
void warm(std::string* unknown) { unknown->reserve(kRobotMaxDatagram); }
void warm_pose(abb::egm::EgmPose* p) {
  warm(p->mutable_unknown_fields());
  warm(p->mutable_pos()->mutable_unknown_fields());
  warm(p->mutable_orient()->mutable_unknown_fields());
  warm(p->mutable_euler()->mutable_unknown_fields());
}

}  // namespace

struct EgmCodec::Impl {
  abb::egm::EgmRobot in;
  abb::egm::EgmSensorPathCorr out;
};

EgmCodec::EgmCodec() : impl_(std::make_unique<Impl>()) {
  abb::egm::EgmRobot& r = impl_->in;
  warm(r.mutable_unknown_fields());
  warm(r.mutable_header()->mutable_unknown_fields());
  warm(r.mutable_feedback()->mutable_unknown_fields());
  warm_pose(r.mutable_feedback()->mutable_cartesian());
  warm(r.mutable_planned()->mutable_unknown_fields());
  warm_pose(r.mutable_planned()->mutable_cartesian());
  r.Clear();
  abb::egm::EgmSensorPathCorr& o = impl_->out;
  o.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_PATH_CORRECTION);
  o.mutable_pathcorr()->mutable_pos()->set_x(0);
}
EgmCodec::~EgmCodec() = default;

RobotBad EgmCodec::parse(const std::uint8_t* buf, std::size_t n, EgmIn* out) noexcept {
  if (n == 0) return RobotBad::kEmpty;
  if (n > kRobotMaxDatagram) return RobotBad::kOversize;
  abb::egm::EgmRobot& r = impl_->in;
  if (!r.ParseFromArray(buf, static_cast<int>(n))) return RobotBad::kProtobuf;
  if (!r.has_header() || !r.header().has_seqno() || r.header().mtype() != abb::egm::EgmHeader::MSGTYPE_DATA)
    return RobotBad::kNoHeader;
  if (!r.has_feedback() || !r.feedback().has_cartesian() || !r.feedback().cartesian().has_pos()) return RobotBad::kNoPose;
  const abb::egm::EgmPose& p = r.feedback().cartesian();
  out->tcp_mm[0] = p.pos().x();
  out->tcp_mm[1] = p.pos().y();
  out->tcp_mm[2] = p.pos().z();
  for (double v : out->tcp_mm)
    if (!std::isfinite(v)) return RobotBad::kNoPose;
  out->seqno = r.header().seqno();
  out->tm = r.header().tm();
  out->have_orient = false;
  if (p.has_orient()) {
    // The tool's z axis: the third column of the quaternion's rotation (u0 = w).
    const double w = p.orient().u0(), x = p.orient().u1(), y = p.orient().u2(), z = p.orient().u3();
    const double nq = w * w + x * x + y * y + z * z;
    if (std::isfinite(nq) && nq > 0.5 && nq < 1.5) {
      const double s = 2.0 / nq;
      out->tool_z[0] = s * (x * z + w * y);
      out->tool_z[1] = s * (y * z - w * x);
      out->tool_z[2] = 1.0 - s * (x * x + y * y);
      out->have_orient = true;
    }
  }
  return RobotBad::kNone;
}

std::size_t EgmCodec::answer(std::uint32_t seqno, std::uint32_t tm_ms, double y_mm, double z_mm, std::uint32_t age_ms,
                             std::uint8_t* out, std::size_t cap) noexcept {
  abb::egm::EgmSensorPathCorr& o = impl_->out;
  o.mutable_header()->set_seqno(seqno);
  o.mutable_header()->set_tm(tm_ms);
  abb::egm::EgmPathCorr* pc = o.mutable_pathcorr();
  pc->mutable_pos()->set_x(0.0);
  pc->mutable_pos()->set_y(y_mm);
  pc->mutable_pos()->set_z(z_mm);
  pc->set_age(age_ms);
  const std::size_t n = o.ByteSizeLong();
  if (n > cap || !o.SerializeToArray(out, static_cast<int>(cap))) return 0;
  return n;
}

}  // namespace seamstream::drivers
