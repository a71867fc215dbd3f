<!-- shref built-in scene "torus": a finely tessellated torus (256 x 128 quads, exact
     analytic vertex normals; written by shref.reference.meshes) tilted so the camera sees
     convex, saddle (concave, self-occluding) and flat-curvature regions. White diffuse.
     Parameters: spp, width, height, fov, origin, target. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="160"/>
    <default name="height" value="120"/>
    <default name="fov" value="52"/>
    <default name="origin" value="0, 0.8, 4"/>
    <default name="target" value="0, 0, 0"/>

    <sensor type="perspective">
        <float name="fov" value="$fov"/>
        <transform name="to_world">
            <lookat origin="$origin" target="$target" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <string name="pixel_format" value="rgba"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="ply">
        <string name="filename" value="meshes/torus.ply"/>
        <transform name="to_world">
            <rotate x="1" angle="50"/>
            <rotate z="1" angle="20"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="1"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
