#include "fusion/io/cli.hpp"

#include <yaml-cpp/exceptions.h>

#include <exception>
#include <iostream>
#include <opencv2/core.hpp>

#include "fusion/core/error.hpp"

namespace fusion::io {

int RunTool(const std::string& tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const Error& e) {
    std::cerr << tool << ": " << e.what() << std::endl;
    return static_cast<int>(e.code());
  } catch (const InternalError& e) {
    std::cerr << tool << ": " << e.what() << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  } catch (const cv::Exception& e) {
    std::cerr << tool << ": internal error (OpenCV): " << e.err << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  } catch (const std::exception& e) {
    std::cerr << tool << ": internal error: " << e.what() << std::endl;
    return static_cast<int>(ExitCode::kInternal);
  }
}

}  // namespace fusion::io
