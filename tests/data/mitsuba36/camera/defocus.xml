<!-- A thin-lens camera focused on the middle sphere: the near and far spheres and the
     floor's pattern of boxes are out of focus. An area light above, a point light to
     the side. Used by tests/camera_shapes.rs ($aperture and $focus set by the test). -->
<scene version="3.0.0">
    <default name="aperture" value="0.3"/>
    <default name="focus" value="4"/>
    <sensor type="thinlens">
        <float name="fov" value="40"/>
        <float name="aperture_radius" value="$aperture"/>
        <float name="focus_distance" value="$focus"/>
        <transform name="to_world">
            <lookat origin="0, 1, -4" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.7, 0.2, 0.1"/></bsdf>
    <bsdf type="diffuse" id="blue"><rgb name="reflectance" value="0.1, 0.2, 0.7"/></bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/><rotate x="1" angle="-90"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.3"/><translate x="-1.2" y="0.3" z="2.5"/>
        </transform>
        <ref id="blue"/>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.9, 0.45, -1.6"/>
        <float name="radius" value="0.45"/>
        <ref id="red"/>
    </shape>
    <shape type="sphere">
        <point name="center" value="0, 0.6, 0"/>
        <float name="radius" value="0.6"/>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.8"/><rotate x="1" angle="90"/><translate y="3"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="point">
        <point name="position" value="2.5, 2, -2"/>
        <rgb name="intensity" value="6"/>
    </emitter>
</scene>
