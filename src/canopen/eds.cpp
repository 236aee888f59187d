#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/hex.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace wtsim::canopen {

namespace {

// Upper-case hex digits, at least `digits` of them.
std::string hex4(std::uint32_t v) {
  return hex_digits(v, 4);
}

void line(std::string& out, const char* key, const std::string& value) {
  if (value.find_first_of("\r\n") != std::string::npos)
    throw std::invalid_argument(std::string("EDS: a line break in ") + key);
  out += key;
  out += '=';
  out += value;
  out += '\n';
}

std::string number(DataType t, std::int64_t v) {
  if (t == DataType::kBoolean) return v ? "1" : "0";
  if (is_signed(t)) return std::to_string(v);
  return "0x" + hex_digits(static_cast<std::uint64_t>(v));
}

std::string default_value(const EntrySpec& s) {
  switch (s.type) {
    case DataType::kVisibleString:
    case DataType::kDomain:
      return s.default_string;
    case DataType::kReal32: {
      char buf[32];
      const int n = std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(s.default_real));
      return std::string(buf, static_cast<std::size_t>(std::max(n, 0)));
    }
    default:
      if (s.node_id_relative)
        return "$NODEID+0x" + hex_digits(static_cast<std::uint64_t>(s.default_value));
      return number(s.type, s.default_value);
  }
}

void entry_keys(std::string& out, const EntrySpec& s) {
  line(out, "DataType", "0x" + hex_digits(static_cast<unsigned>(s.type), 4));
  line(out, "AccessType", to_string(s.access));
  if (s.type != DataType::kDomain) line(out, "DefaultValue", default_value(s));
  if (s.low_limit) line(out, "LowLimit", number(s.type, *s.low_limit));
  if (s.high_limit) line(out, "HighLimit", number(s.type, *s.high_limit));
  line(out, "PDOMapping", s.pdo_mappable ? "1" : "0");
}

void object_list(std::string& out, const char* section, const std::vector<std::uint16_t>& idx) {
  out += '[';
  out += section;
  out += "]\n";
  line(out, "SupportedObjects", std::to_string(idx.size()));
  for (std::size_t i = 0; i < idx.size(); ++i)
    line(out, std::to_string(i + 1).c_str(), "0x" + hex4(idx[i]));
  out += '\n';
}

}  // namespace

std::string write_eds(const ObjectDictionary& od, const EdsInfo& info) {
  for (const std::uint16_t m : {0x1000, 0x1001, 0x1018})
    if (!od.find_object(m))
      throw std::invalid_argument("EDS: the mandatory object 0x" + hex4(m) + " is missing");
  static constexpr unsigned kRates[] = {10, 20, 50, 125, 250, 500, 800, 1000};
  for (const unsigned r : info.baud_rates_kbit)
    if (std::find(std::begin(kRates), std::end(kRates), r) == std::end(kRates))
      throw std::invalid_argument("EDS: " + std::to_string(r) + " kbit/s is not a CiA bit rate");

  std::vector<std::uint16_t> mandatory, optional, manufacturer;
  unsigned rx = 0, tx = 0;
  for (const ObjectInfo& o : od.objects()) {
    if (o.index == 0x1000 || o.index == 0x1001 || o.index == 0x1018)
      mandatory.push_back(o.index);
    else if (o.index >= 0x2000 && o.index <= 0x5FFF)
      manufacturer.push_back(o.index);
    else
      optional.push_back(o.index);
    if (o.index >= 0x1400 && o.index <= 0x15FF) ++rx;
    if (o.index >= 0x1800 && o.index <= 0x19FF) ++tx;
  }

  std::string out;
  out += "[FileInfo]\n";
  line(out, "FileName", info.file_name);
  line(out, "FileVersion", std::to_string(info.file_version));
  line(out, "FileRevision", std::to_string(info.file_revision));
  line(out, "EDSVersion", "4.0");
  line(out, "Description", info.description);
  line(out, "CreationTime", info.creation_time);
  line(out, "CreationDate", info.creation_date);
  line(out, "CreatedBy", info.created_by);
  line(out, "ModificationTime", info.creation_time);
  line(out, "ModificationDate", info.creation_date);
  line(out, "ModifiedBy", info.created_by);
  out += "\n[DeviceInfo]\n";
  line(out, "VendorName", info.vendor_name);
  line(out, "VendorNumber", "0x" + hex_digits(info.vendor_number));
  line(out, "ProductName", info.product_name);
  line(out, "ProductNumber", "0x" + hex_digits(info.product_number));
  line(out, "RevisionNumber", "0x" + hex_digits(info.revision_number));
  line(out, "OrderCode", info.order_code);
  for (const unsigned r : kRates) {
    const bool on = std::find(info.baud_rates_kbit.begin(), info.baud_rates_kbit.end(), r) !=
                    info.baud_rates_kbit.end();
    line(out, ("BaudRate_" + std::to_string(r)).c_str(), on ? "1" : "0");
  }
  line(out, "SimpleBootUpMaster", "0");
  line(out, "SimpleBootUpSlave", "1");
  line(out, "Granularity", "8");
  line(out, "DynamicChannelsSupported", "0");
  line(out, "GroupMessaging", "0");
  line(out, "NrOfRXPDO", std::to_string(rx));
  line(out, "NrOfTXPDO", std::to_string(tx));
  line(out, "LSS_Supported", "0");
  out += "\n[DummyUsage]\n";
  for (int d = 1; d <= 7; ++d)
    line(out, ("Dummy" + hex_digits(static_cast<unsigned>(d), 4)).c_str(), "0");
  out += '\n';

  object_list(out, "MandatoryObjects", mandatory);
  object_list(out, "OptionalObjects", optional);
  object_list(out, "ManufacturerObjects", manufacturer);

  const auto entries = od.entries();
  for (const ObjectInfo& o : od.objects()) {
    const std::string name = hex4(o.index);
    out += '[' + name + "]\n";
    line(out, "ParameterName", o.name);
    line(out, "ObjectType", "0x" + hex_digits(static_cast<unsigned>(o.type)));
    const auto first = std::find_if(entries.begin(), entries.end(),
                                    [&](const EntryInfo& e) { return e.index == o.index; });
    const auto last =
        std::find_if(first, entries.end(), [&](const EntryInfo& e) { return e.index != o.index; });
    if (o.type == ObjectType::kVar) {
      entry_keys(out, first->spec);
      out += '\n';
      continue;
    }
    line(out, "SubNumber", std::to_string(last - first));
    out += '\n';
    for (auto e = first; e != last; ++e) {
      out += '[' + name + "sub" + hex_digits(e->spec.subindex) + "]\n";
      line(out, "ParameterName", e->spec.name);
      line(out, "ObjectType", "0x7");
      entry_keys(out, e->spec);
      out += '\n';
    }
  }
  return out;
}

}  // namespace wtsim::canopen
