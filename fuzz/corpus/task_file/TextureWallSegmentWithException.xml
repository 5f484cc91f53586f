<Task name="TextureWallSegmentWithException" priority="0.5" permanent="0" replay="0" description="Experiment 5 (§7.2.3, Fig. 7.14): texture a wall segment; people who come close are tracked, not photographed">
  <Target name="segment" description="the untextured wall segment, given when the Task is added"/>
  <Action filename="ComputeImagePosesGuarded.xml" order="0" wall="1" last="0"/>
  <Action filename="StitchTexture.xml" order="1" wall="0" last="1"/>
</Task>
