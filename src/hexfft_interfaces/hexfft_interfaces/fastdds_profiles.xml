<?xml version="1.0" encoding="UTF-8" ?>
<!--
  hexfft's default Fast DDS profile (hexfft_interfaces.network.ensure_large_sample_transport
  points FASTRTPS_DEFAULT_PROFILES_FILE here when the user has not chosen a profile file).

  It adds one thing: a shared-memory transport whose segment holds whole camera frames.
  Fast DDS's own shared-memory segment is 512 KiB, smaller than one 640x480 bgr8 frame
  (0.92 MB; HEXA's 1280x720 frames are 2.76 MB). Such samples then travel as UDP fragments
  over loopback, and with best-effort QoS a lost fragment loses the frame: between processes on
  a 2-core machine 19-26 of 30 frames a second arrived, and all 30 with this segment.
  Everything else (discovery range, the rmw's own transports) stays as the rmw sets it.
  Shared memory never leaves the machine.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>hexfft_shm_camera_frames</transport_id>
      <type>SHM</type>
      <!-- 8 MiB: two 1280x720 bgr8 frames with headroom; tmpfs pages are taken as used. -->
      <segment_size>8388608</segment_size>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hexfft_default_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>hexfft_shm_camera_frames</transport_id>
      </userTransports>
    </rtps>
  </participant>
</profiles>
