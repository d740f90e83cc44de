<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile of the rcm nodes (rcm_node_tools.dds.use_service_profile sets it when no
     other Fast DDS XML is in use). A service's reply writer waits for the client's reply reader
     to be matched for max_blocking_time before it drops the reply ("failed to send response
     (timeout): client will not receive response"); Fast DDS's default of 100 ms was too short on
     a loaded 2-core machine, where a client that had just found the service lost its answer.
     The price: a reply to a client that has gone can hold its executor thread for the 2 s. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <publisher profile_name="service">
      <qos>
        <reliability>
          <max_blocking_time>
            <sec>2</sec>
            <nanosec>0</nanosec>
          </max_blocking_time>
        </reliability>
      </qos>
    </publisher>
  </profiles>
</dds>
