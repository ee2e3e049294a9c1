hybridmap_module(drone
  SOURCES tello_protocol.cc h264.cc tello_link.cc tello_emulator.cc flight.cc drone_client.cc
          keyboard.cc gamepad.cc
  DEPS hybridmap::client hybridmap::tracking hybridmap::sim hybridmap::net hybridmap::io
       hybridmap::core
  PRIVATE_DEPS PkgConfig::FFMPEG PkgConfig::SDL2 ${OpenCV_LIBS})

hybridmap_test(drone_test
  SOURCES tello_protocol_test.cc h264_test.cc tello_emulator_test.cc flight_test.cc
          drone_client_test.cc
  DEPS hybridmap::drone hybridmap::sim hybridmap::server)
