// The ONVIF answer parsers fed random bytes and mutations of well-formed answers (fixed seeds):
// none may crash or hang, and whatever they refuse is a garbled reply or a device error (a fault)
// with a message. Also: the PasswordDigest of the OASIS Username Token Profile's own example.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <string>
#include <vector>

#include "drivers/onvif/onvif_soap.h"

namespace ptzcal::drivers::onvif {
namespace {

const char* kEnvelopeHead =
    "<?xml version=\"1.0\"?><e:Envelope xmlns:e=\"http://www.w3.org/2003/05/soap-envelope\" "
    "xmlns:tt=\"http://www.onvif.org/ver10/schema\" xmlns:tds=\"http://www.onvif.org/ver10/device/wsdl\" "
    "xmlns:trt=\"http://www.onvif.org/ver10/media/wsdl\" xmlns:tptz=\"http://www.onvif.org/ver20/ptz/wsdl\" "
    "xmlns:ter=\"http://www.onvif.org/ver10/error\"><e:Body>";
const char* kEnvelopeTail = "</e:Body></e:Envelope>";

std::string Wrap(const std::string& body) { return kEnvelopeHead + body + kEnvelopeTail; }

struct Case {
  std::string name;
  std::string valid;
  std::function<bool(std::string_view, Error*)> parse;  // true when parsed; else *error set
};

template <typename F>
std::function<bool(std::string_view, Error*)> Parser(F f) {
  return [f](std::string_view body, Error* e) {
    auto r = f(body);
    if (r) return true;
    *e = r.error();
    return false;
  };
}

std::vector<Case> Cases() {
  return {
      {"GetStatus",
       Wrap("<tptz:GetStatusResponse><tptz:PTZStatus><tt:Position><tt:PanTilt x=\"0.25\" y=\"-0.5\" "
            "space=\"http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace\"/><tt:Zoom x=\"0.1\"/>"
            "</tt:Position><tt:MoveStatus><tt:PanTilt>MOVING</tt:PanTilt><tt:Zoom>IDLE</tt:Zoom></tt:MoveStatus>"
            "</tptz:PTZStatus></tptz:GetStatusResponse>"),
       Parser(ParseGetStatus)},
      {"GetConfigurationOptions",
       Wrap("<tptz:GetConfigurationOptionsResponse><tptz:PTZConfigurationOptions><tt:Spaces>"
            "<tt:AbsolutePanTiltPositionSpace><tt:URI>u</tt:URI><tt:XRange><tt:Min>-1</tt:Min><tt:Max>1</tt:Max>"
            "</tt:XRange><tt:YRange><tt:Min>-1</tt:Min><tt:Max>1</tt:Max></tt:YRange></tt:AbsolutePanTiltPositionSpace>"
            "<tt:AbsoluteZoomPositionSpace><tt:URI>z</tt:URI><tt:XRange><tt:Min>0</tt:Min><tt:Max>1</tt:Max>"
            "</tt:XRange></tt:AbsoluteZoomPositionSpace></tt:Spaces></tptz:PTZConfigurationOptions>"
            "</tptz:GetConfigurationOptionsResponse>"),
       Parser(ParseGetConfigurationOptions)},
      {"GetProfiles",
       Wrap("<trt:GetProfilesResponse><trt:Profiles token=\"a\"><tt:Name>n</tt:Name></trt:Profiles>"
            "<trt:Profiles token=\"b\"><tt:PTZConfiguration token=\"c\"/></trt:Profiles></trt:GetProfilesResponse>"),
       Parser(ParseGetProfiles)},
      {"GetServices",
       Wrap("<tds:GetServicesResponse><tds:Service><tds:Namespace>http://www.onvif.org/ver20/ptz/wsdl"
            "</tds:Namespace><tds:XAddr>http://x/ptz</tds:XAddr></tds:Service></tds:GetServicesResponse>"),
       Parser(ParseGetServices)},
      {"GetCapabilities",
       Wrap("<tds:GetCapabilitiesResponse><tds:Capabilities><tt:PTZ><tt:XAddr>http://x/p</tt:XAddr></tt:PTZ>"
            "</tds:Capabilities></tds:GetCapabilitiesResponse>"),
       Parser(ParseGetCapabilities)},
      {"GetSystemDateAndTime",
       Wrap("<tds:GetSystemDateAndTimeResponse><tds:SystemDateAndTime><tt:UTCDateTime><tt:Date><tt:Year>2026"
            "</tt:Year><tt:Month>12</tt:Month><tt:Day>17</tt:Day></tt:Date><tt:Time><tt:Hour>21</tt:Hour>"
            "<tt:Minute>3</tt:Minute><tt:Second>4</tt:Second></tt:Time></tt:UTCDateTime></tds:SystemDateAndTime>"
            "</tds:GetSystemDateAndTimeResponse>"),
       Parser(ParseGetSystemDateAndTime)},
      {"GetStreamUri",
       Wrap("<trt:GetStreamUriResponse><trt:MediaUri><tt:Uri>rtsp://x/s</tt:Uri></trt:MediaUri>"
            "</trt:GetStreamUriResponse>"),
       Parser(ParseGetStreamUri)},
      {"Stop", Wrap("<tptz:StopResponse/>"),
       Parser([](std::string_view b) { return ParseEmptyResponse(b, kPtzNamespace, "Stop"); })},
      {"Fault",
       Wrap("<e:Fault><e:Code><e:Value>e:Sender</e:Value><e:Subcode><e:Value>ter:InvalidArgVal</e:Value>"
            "<e:Subcode><e:Value>ter:NoProfile</e:Value></e:Subcode></e:Subcode></e:Code><e:Reason>"
            "<e:Text xml:lang=\"en\">no such profile</e:Text></e:Reason></e:Fault>"),
       Parser(ParseGetStatus)},
  };
}

void ExpectCleanError(const Error& e, const std::string& what) {
  EXPECT_TRUE(e.code == Errc::kGarbledReply || e.code == Errc::kDeviceError) << what << ": " << e.ToString();
  EXPECT_FALSE(e.message.empty()) << what;
}

TEST(OnvifSoapTest, TheWellFormedAnswersParse) {
  for (const auto& c : Cases()) {
    Error e;
    const bool parsed = c.parse(c.valid, &e);
    if (c.name == "Fault") {
      ASSERT_FALSE(parsed);
      EXPECT_EQ(e.code, Errc::kDeviceError);
      EXPECT_THAT(e.message, ::testing::HasSubstr("e:Sender/ter:NoProfile: no such profile"));
    } else {
      EXPECT_TRUE(parsed) << c.name << ": " << e.ToString();
    }
  }
  auto status = ParseGetStatus(Cases()[0].valid);
  ASSERT_TRUE(status);
  EXPECT_EQ(status->pan_tilt->x, 0.25);
  EXPECT_EQ(status->pan_tilt->y, -0.5);
  EXPECT_EQ(status->zoom->x, 0.1);
  EXPECT_EQ(status->pan_tilt_moving, true);
  EXPECT_EQ(status->zoom_moving, false);
  auto profiles = ParseGetProfiles(Cases()[2].valid);
  ASSERT_TRUE(profiles);
  ASSERT_EQ(profiles->size(), 2u);
  EXPECT_EQ((*profiles)[0].ptz_configuration, "");
  EXPECT_EQ((*profiles)[1].ptz_configuration, "c");
}

TEST(OnvifSoapTest, ElementsAreMatchedByNamespaceNotByPrefix) {
  // The same answer with other prefixes parses; with the right prefix bound to another namespace
  // it does not.
  const std::string other =
      "<S:Envelope xmlns:S=\"http://www.w3.org/2003/05/soap-envelope\"><S:Body>"
      "<p:StopResponse xmlns:p=\"http://www.onvif.org/ver20/ptz/wsdl\"/></S:Body></S:Envelope>";
  EXPECT_TRUE(ParseEmptyResponse(other, kPtzNamespace, "Stop"));
  const std::string soap11 =
      "<S:Envelope xmlns:S=\"http://schemas.xmlsoap.org/soap/envelope/\"><S:Body>"
      "<p:StopResponse xmlns:p=\"http://www.onvif.org/ver20/ptz/wsdl\"/></S:Body></S:Envelope>";
  auto r = ParseEmptyResponse(soap11, kPtzNamespace, "Stop");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  const std::string wrong_ns =
      "<S:Envelope xmlns:S=\"http://www.w3.org/2003/05/soap-envelope\"><S:Body>"
      "<tptz:StopResponse xmlns:tptz=\"http://example.com/not-onvif\"/></S:Body></S:Envelope>";
  EXPECT_FALSE(ParseEmptyResponse(wrong_ns, kPtzNamespace, "Stop"));
}

// The expected value was computed outside the code, with the openssl command line:
//   printf 'abcdefghijklmnop2026-12-17T21:00:00Zsecret' | openssl sha1 -binary | base64
TEST(OnvifSoapTest, PasswordDigestIsBase64OfSha1OfNonceCreatedPassword) {
  EXPECT_EQ(PasswordDigest("abcdefghijklmnop", "2026-12-17T21:00:00Z", "secret"), "/lU/f7MRqW9jcyFsOoEqfqx8/Yg=");
  auto t = MakeUsernameToken("admin", "secret", 0);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->created, "1970-01-01T00:00:00Z");
  EXPECT_EQ(t->nonce_base64.size(), 24u) << "16 bytes of nonce";
  auto u = MakeUsernameToken("admin", "secret", 0);
  EXPECT_NE(t->nonce_base64, u->nonce_base64) << "a fresh nonce each time";
}

TEST(OnvifSoapFuzzTest, RandomAndMutatedAnswersNeverCrashAndFailCleanly) {
  std::mt19937 rng(20261217);
  const std::string alphabet = "<>/=\"' :abcdeEnvlopBdyxmlnsStatusResponse0123456789.-&;\n\t\x01\xff";
  int parsed = 0, refused = 0;
  for (const auto& c : Cases()) {
    for (int i = 0; i < 600; ++i) {
      std::string body;
      const int kind = i % 4;
      if (kind == 0) {  // random bytes
        std::uniform_int_distribution<int> len(0, 300), byte(0, 255);
        const int n = len(rng);
        for (int k = 0; k < n; ++k) body.push_back(static_cast<char>(byte(rng)));
      } else if (kind == 1) {  // random text over XML's alphabet
        std::uniform_int_distribution<int> len(0, 400);
        std::uniform_int_distribution<size_t> pick(0, alphabet.size() - 1);
        const int n = len(rng);
        for (int k = 0; k < n; ++k) body.push_back(alphabet[pick(rng)]);
      } else if (kind == 2) {  // the valid answer, truncated
        std::uniform_int_distribution<size_t> at(0, c.valid.size());
        body = c.valid.substr(0, at(rng));
      } else {  // the valid answer with a few bytes flipped, deleted or inserted
        body = c.valid;
        std::uniform_int_distribution<int> edits(1, 6);
        const int n = edits(rng);
        for (int k = 0; k < n && !body.empty(); ++k) {
          std::uniform_int_distribution<size_t> at(0, body.size() - 1);
          std::uniform_int_distribution<size_t> pick(0, alphabet.size() - 1);
          const size_t p = at(rng);
          switch (k % 3) {
            case 0: body[p] = alphabet[pick(rng)]; break;
            case 1: body.erase(p, 1); break;
            default: body.insert(p, 1, alphabet[pick(rng)]); break;
          }
        }
      }
      Error e;
      if (c.parse(body, &e)) {
        ++parsed;
      } else {
        ++refused;
        ExpectCleanError(e, c.name + " #" + std::to_string(i));
      }
    }
  }
  EXPECT_GT(refused, 3000) << "the mutations should mostly break the answers";
  EXPECT_GT(parsed, 0) << "some mutations (in text content) leave an answer that parses";
}

}  // namespace
}  // namespace ptzcal::drivers::onvif
