<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS discovery tuned for the loop's short-lived processes (ul_inverse.loop sets
     FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already). With the
     defaults, a process that joins a running loop (a goal command) was seen by the others
     only after up to ~3 s here; announcing every 0.5 s, and 10 times at 0.1 s at start,
     brings that to ~0.3 s. Use it by hand with
       export FASTRTPS_DEFAULT_PROFILES_FILE=config/fastdds_discovery.xml -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ul_inverse_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
