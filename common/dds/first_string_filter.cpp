#include "common/dds/first_string_filter.hpp"

#include <cstdint>
#include <cstring>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>

namespace rgbd::dds::detail {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Passes a sample whose first member, a string, equals `value`. Reads the
// plain CDR of fastddsgen's types: a 4-byte encapsulation header, then the
// string's length (with its NUL) and bytes.
class FirstStringEquals final : public fdds::IContentFilter {
 public:
  explicit FirstStringEquals(std::string value) : value_(std::move(value)) {}
  void set(std::string value) { value_ = std::move(value); }

  // Writer's sending thread or reader's receive thread.
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&,
                const GUID_t&) const override {
    const uint8_t* d = payload.data;
    if (d == nullptr || payload.length < 8) return false;
    // Another encoding than CDR_BE / CDR_LE: let it through, the reader's
    // owner checks the id anyway; dropping could lose a reply.
    if (d[0] != 0 || d[1] > 1) return true;
    const bool little = d[1] == 1;
    const uint32_t size =
        little
            ? (uint32_t{d[4]} | uint32_t{d[5]} << 8 | uint32_t{d[6]} << 16 | uint32_t{d[7]} << 24)
            : (uint32_t{d[7]} | uint32_t{d[6]} << 8 | uint32_t{d[5]} << 16 | uint32_t{d[4]} << 24);
    if (size == 0 || size > payload.length - 8) return false;
    return size - 1 == value_.size() && std::memcmp(d + 8, value_.data(), value_.size()) == 0;
  }

 private:
  std::string value_;
};

// The parameter as a string literal ('...'), as DDS SQL writes one.
bool unquote(const char* parameter, std::string* value) {
  const size_t n = parameter == nullptr ? 0 : std::strlen(parameter);
  if (n < 2 || parameter[0] != '\'' || parameter[n - 1] != '\'') return false;
  value->assign(parameter + 1, n - 2);
  return value->find('\'') == std::string::npos;
}

class Factory final : public fdds::IContentFilterFactory {
 public:
  ReturnCode_t create_content_filter(const char* filter_class_name, const char*,
                                     const fdds::TopicDataType*, const char*,
                                     const ParameterSeq& filter_parameters,
                                     fdds::IContentFilter*& filter_instance) override {
    if (std::strcmp(filter_class_name, kFirstStringFilterClass) != 0 ||
        filter_parameters.length() != 1)
      return ReturnCode_t::RETCODE_BAD_PARAMETER;
    std::string value;
    if (!unquote(filter_parameters[0], &value)) return ReturnCode_t::RETCODE_BAD_PARAMETER;
    // Fast DDS hands back the instance it made before when the parameters change.
    if (filter_instance != nullptr) {
      static_cast<FirstStringEquals*>(filter_instance)->set(std::move(value));
    } else {
      filter_instance = new FirstStringEquals(std::move(value));
    }
    return ReturnCode_t::RETCODE_OK;
  }

  ReturnCode_t delete_content_filter(const char*, fdds::IContentFilter* filter_instance) override {
    delete static_cast<FirstStringEquals*>(filter_instance);
    return ReturnCode_t::RETCODE_OK;
  }
};

}  // namespace

bool register_first_string_filter(fdds::DomainParticipant* participant) {
  // Never destroyed: participants may outlive any static of ours.
  static Factory* const factory = new Factory();
  return participant->register_content_filter_factory(kFirstStringFilterClass, factory) ==
         ReturnCode_t::RETCODE_OK;
}

}  // namespace rgbd::dds::detail
