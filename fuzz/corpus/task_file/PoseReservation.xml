<Task name="PoseReservation" priority="0.5" permanent="0" replay="0" description="Experiments 1 and 3 (§7.1.1, §7.2.1): ten Random goto Actions time-share the base pose">
  <Action filename="RandomGoto.xml" order="0" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="1" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="2" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="3" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="4" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="5" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="6" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="7" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="8" wall="0" last="0"/>
  <Action filename="RandomGoto.xml" order="9" wall="0" last="0"/>
  <Action filename="" order="10" wall="0" last="1"/>
</Task>
