# fusion-plan: open-loop DWA replay on a log (issue 7).
fusion_add_app(NAME fusion-plan SOURCES main.cpp DEPS fusion::pipeline fusion::plan fusion::costmap opencv_imgproc)
