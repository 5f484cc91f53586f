<Task name="TextureWallSegment" priority="0.5" permanent="0" replay="0" description="Experiment 4 (§7.2.2, Fig. 7.12): texture map one wall segment with the base and the PTU">
  <Target name="segment" description="the untextured wall segment, given when the Task is added"/>
  <Action filename="ComputeImagePoses.xml" order="0" wall="1" last="0"/>
  <Action filename="StitchTexture.xml" order="1" wall="0" last="1"/>
</Task>
