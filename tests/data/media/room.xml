<scene version="3.0.0">
    <!-- A Cornell-like room [-1, 1]^3 open towards +z, lit by a small square area light
         under its ceiling, seen by a 48 x 48 camera: the room the media scenes of this
         folder are put in (included by fog_box.xml, glass_liquid.xml, cloud.xml and
         nested.xml). Written for Weld's tests after Mitsuba 3's documentation. -->
    <default name="spp" value="64"/>
    <default name="max_depth" value="12"/>
    <default name="res" value="48"/>
    <default name="light_size" value="0.25"/>
    <default name="light_radiance" value="20"/>

    <integrator type="volpath">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 3.8" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf>
    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.6, 0.08, 0.06"/></bsdf>
    <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.1, 0.5, 0.1"/></bsdf>

    <!-- floor, ceiling, back wall: normals into the room -->
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/><translate y="1"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><translate z="-1"/></transform>
        <ref id="white"/>
    </shape>
    <!-- left (red) and right (green) walls -->
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="90"/><translate x="-1"/></transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="-90"/><translate x="1"/></transform>
        <ref id="green"/>
    </shape>
    <!-- the light, facing down -->
    <shape type="rectangle">
        <transform name="to_world"><scale value="$light_size"/><rotate x="1" angle="90"/><translate y="0.99"/></transform>
        <emitter type="area"><rgb name="radiance" value="$light_radiance"/></emitter>
    </shape>
</scene>
